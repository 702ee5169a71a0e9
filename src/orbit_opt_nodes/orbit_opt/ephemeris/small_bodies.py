"""Small bodies as Keplerian orbits (elements in small_bodies.json, each with its source).

Elements are heliocentric osculating, J2000 ecliptic; the state is rotated into the ICRF
(equatorial) frame of the planetary ephemeris by the IAU 1976 obliquity 84381.448 arcsec
(the value JPL Horizons uses for its "IAU76/J2000" ecliptic). Propagation is two-body with
the GM the source used for the elements (mu_au3_d2), in the source's AU (au_km, default the
IAU 2012 149597870.7 km; the GTOC5 data use 1.49597870691e8 km): a two-body fit is only
consistent with the mu it was fitted with. Epochs MJD2000 = JD - 2451544.5 (TDB).
Units out: km, km/s, km/s^2 (day = 86400 s).
"""
from __future__ import annotations

import json
import math
import os
from functools import lru_cache

import numpy as np

from orbit_opt.constants import AU_KM, DAY_S, MJD2000_JD
from orbit_opt.ephemeris.de421 import EpochOutOfRange

# Two-body propagation of osculating elements is meaningless a century away from their epoch
MAX_PROPAGATION_DAYS = 100 * 365.25
_PATH = os.path.join(os.path.dirname(__file__), "small_bodies.json")


@lru_cache(maxsize=1)
def catalogue() -> dict:
    with open(_PATH) as fh:
        return json.load(fh)


def known(name: str) -> bool:
    return name.lower() in {k.lower() for k in catalogue()["bodies"]}


def _entry(name: str) -> dict:
    for k, v in catalogue()["bodies"].items():
        if k.lower() == name.lower():
            return v
    raise KeyError(f"small body {name!r} not in small_bodies.json")


def ecliptic_to_icrf(obliquity_arcsec: float) -> np.ndarray:
    eps = math.radians(obliquity_arcsec / 3600.0)
    c, s = math.cos(eps), math.sin(eps)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def kepler_state(el: dict, t_jd: float):
    """Ecliptic r [AU], v [AU/d] at t_jd from elements el (two-body)."""
    mu = el["mu_au3_d2"]
    a, e = el["a_au"], el["e"]
    i, O, w = (math.radians(el[k]) for k in ("i_deg", "raan_deg", "argp_deg"))
    n = math.sqrt(mu / a ** 3)
    M = math.radians(el["mean_anomaly_deg"]) + n * (t_jd - el["epoch_jd_tdb"])
    M = math.remainder(M, 2.0 * math.pi)
    E = M if e < 0.8 else math.pi
    for _ in range(50):
        dE = (E - e * math.sin(E) - M) / (1.0 - e * math.cos(E))
        E -= dE
        if abs(dE) < 1e-15:
            break
    cE, sE = math.cos(E), math.sin(E)
    b = a * math.sqrt(1.0 - e * e)
    r_pf = np.array([a * (cE - e), b * sE, 0.0])
    edot = n / (1.0 - e * cE)
    v_pf = np.array([-a * sE * edot, b * cE * edot, 0.0])
    cO, sO, cw, sw, ci, si = math.cos(O), math.sin(O), math.cos(w), math.sin(w), math.cos(i), math.sin(i)
    R = np.array([[cO * cw - sO * sw * ci, -cO * sw - sO * cw * ci, sO * si],
                  [sO * cw + cO * sw * ci, -sO * sw + cO * cw * ci, -cO * si],
                  [sw * si, cw * si, ci]])
    return R @ r_pf, R @ v_pf


def state(name: str, t_mjd2000: float):
    """Heliocentric ICRF r [km], v [km/s], a [km/s^2] of a catalogued small body."""
    ent = _entry(name)
    if ent.get("elements") is None:
        raise ValueError(f"small body {name!r} has no elements in small_bodies.json "
                         f"({ent.get('source', 'no source')})")
    el = ent["elements"]
    dt = t_mjd2000 + MJD2000_JD - el["epoch_jd_tdb"]
    if not abs(dt) <= MAX_PROPAGATION_DAYS:          # also catches NaN
        raise EpochOutOfRange(
            f"epoch {t_mjd2000} MJD2000 is {dt:.0f} days from {name!r}'s element epoch "
            f"(JD {el['epoch_jd_tdb']}); small bodies are propagated at most "
            f"{MAX_PROPAGATION_DAYS:.0f} days")
    r, v = kepler_state(el, t_mjd2000 + MJD2000_JD)
    Q = ecliptic_to_icrf(catalogue()["obliquity_arcsec"])
    au = el.get("au_km", AU_KM)
    r, v = Q @ r * au, Q @ v * au / DAY_S
    mu_km = el["mu_au3_d2"] * au ** 3 / DAY_S ** 2
    return r, v, -mu_km * r / np.linalg.norm(r) ** 3
