"""Circular restricted three-body problem (paper 001 section 5): constants, ballistic
dynamics with the STM, halo orbits. ROS-free; heyoka for the numerics."""
from orbit_opt.cr3bp.earth_moon import (EARTH_MOON, EARTH_MOON_SIDEREAL, LIBRATION_POINTS,
                                        SystemConstants, earth_moon, libration_point)
from orbit_opt.cr3bp.halo import HaloOrbit, halo_orbit

__all__ = ["EARTH_MOON", "EARTH_MOON_SIDEREAL", "LIBRATION_POINTS", "SystemConstants",
           "earth_moon", "libration_point", "HaloOrbit", "halo_orbit"]
