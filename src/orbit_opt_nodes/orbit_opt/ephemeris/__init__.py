"""Heliocentric ICRF states of solar-system bodies (km, km/s, km/s^2; epochs MJD2000 TDB).

  de421.planet_state      planets, Sun, Moon from JPL DE421 (conventions in de421.py)
  small_bodies.state      asteroids from Keplerian elements (small_bodies.json, sources named)
  body_state(name, t)     either, by name
"""
from orbit_opt.ephemeris import small_bodies
from orbit_opt.ephemeris.de421 import MU_SUN_KM3_S2, EpochOutOfRange, planet_state  # noqa: F401


def body_state(name: str, t_mjd2000: float):
    """(r, v, a) heliocentric ICRF of a DE421 body or a catalogued small body."""
    if small_bodies.known(name):
        return small_bodies.state(name, t_mjd2000)
    return planet_state(name, t_mjd2000)
