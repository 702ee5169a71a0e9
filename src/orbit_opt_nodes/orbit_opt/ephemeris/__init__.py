"""Heliocentric ICRF states of solar-system bodies (km, km/s, km/s^2; epochs MJD2000 TDB).

  de421.planet_state      planets, Sun, Moon from JPL DE421 (conventions in de421.py)
  small_bodies.state      the catalogued asteroids (small_bodies.json, sources named)
  bodies.register         a problem's own bodies: Keplerian elements or an SPK kernel
  body_state(name, t)     any of them, by name (bodies.body_state)
"""
from orbit_opt.ephemeris import bodies, small_bodies  # noqa: F401
from orbit_opt.ephemeris.bodies import (  # noqa: F401
    BodyDefinition,
    Elements,
    Spk,
    body_state,
    check_span,
    coverage,
    known,
    record_bodies,
    register,
    register_all,
)
from orbit_opt.ephemeris.de421 import MU_SUN_KM3_S2, EpochOutOfRange, planet_state  # noqa: F401
