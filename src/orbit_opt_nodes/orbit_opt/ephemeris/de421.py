"""Heliocentric planet states from JPL DE421 (the `de421` package, read with jplephem).

Conventions (stated once, used everywhere):
  * frame: ICRF (equatorial), the ephemeris's own axes;
  * epochs: MJD2000 = JD - 2451544.5, taken as TDB (DE421's time argument);
  * heliocentric state = (SSB -> body) - (SSB -> Sun);
  * Earth = EMB - Moon_geocentric / (1 + EMRAT); "mars" etc. are the system barycentres
    (a planet's own offset from its barycentre is metres for Mars);
  * Sun GM = DE421's own GMS = 2.959122082855911e-4 AU^3/d^2 with its AU
    = 149597870.6996262 km, i.e. MU_SUN_KM3_S2 = 132712440040.9446 km^3/s^2;
  * units km, km/s, km/s^2.

The `de421` package stores the Chebyshev coefficients as numpy arrays (one uniform
sub-interval per set); jplephem.ephem.Ephemeris loads them. Position, velocity AND
acceleration are evaluated here from the same Chebyshev series (first and second
derivatives of the polynomial): the acceleration of the departure and arrival bodies enters
the free-epoch gradients dJ/dt0 = -H(t0) + lambda.[v_b; a_b].
An epoch outside the ephemeris span raises EpochOutOfRange (a ValueError) naming both.
"""
from __future__ import annotations

import threading

import numpy as np

from orbit_opt.constants import DAY_S, MJD2000_JD

MU_SUN_KM3_S2 = 132712440040.9446   # DE421 GMS with its AU, see module docstring

BODIES = {"mercury": "mercury", "venus": "venus", "earth": "earth", "emb": "earthmoon",
           "moon": "moon", "mars": "mars", "jupiter": "jupiter", "saturn": "saturn",
           "uranus": "uranus", "neptune": "neptune", "pluto": "pluto", "sun": "sun"}


class EpochOutOfRange(ValueError):
    pass


class DE421:
    """Chebyshev evaluation of DE421 with two derivatives (thread-safe lazy loading)."""

    def __init__(self):
        import de421  # lazy: opening the 17 MB kernel waits for the first state asked
        from jplephem.ephem import Ephemeris
        self._eph = Ephemeris(de421)
        self.emrat = float(self._eph.EMRAT)
        self.au_km = float(self._eph.AU)
        self.jd_start = float(self._eph.jalpha)
        self.jd_end = float(self._eph.jomega)
        self.gms_au3_d2 = float(self._eph.GMS)
        self._lock = threading.Lock()

    @property
    def span_mjd2000(self) -> tuple[float, float]:
        return self.jd_start - MJD2000_JD, self.jd_end - MJD2000_JD

    def mu_sun_km3_s2(self) -> float:
        return self.gms_au3_d2 * self.au_km ** 3 / DAY_S ** 2

    def _raw(self, name: str, jd: float):
        """SSB-relative (or geocentric for the Moon) r km, v km/day, a km/day^2."""
        with self._lock:
            coeffs = self._eph.load(name)
        n_sets, _, n_coef = coeffs.shape
        days = (self.jd_end - self.jd_start) / n_sets
        index, offset = divmod(jd - self.jd_start, days)
        index = int(index)
        if index == n_sets:      # the very last instant belongs to the last set
            index -= 1
            offset += days
        c = coeffs[index]        # (3, n_coef)
        t = 2.0 * offset / days - 1.0
        T = np.zeros(n_coef)
        dT = np.zeros(n_coef)
        ddT = np.zeros(n_coef)
        T[0] = 1.0
        T[1] = t
        dT[1] = 1.0
        for i in range(2, n_coef):
            T[i] = 2.0 * t * T[i - 1] - T[i - 2]
            dT[i] = 2.0 * t * dT[i - 1] - dT[i - 2] + 2.0 * T[i - 1]
            ddT[i] = 2.0 * t * ddT[i - 1] - ddT[i - 2] + 4.0 * dT[i - 1]
        s = 2.0 / days
        return c @ T, (c @ dT) * s, (c @ ddT) * s * s

    def _check(self, t_mjd2000: float):
        jd = float(t_mjd2000) + MJD2000_JD
        if not (self.jd_start <= jd <= self.jd_end):
            a, b = self.span_mjd2000
            raise EpochOutOfRange(
                f"epoch {t_mjd2000} MJD2000 is outside DE421's span "
                f"[{a:.1f}, {b:.1f}] MJD2000 (JD {self.jd_start} .. {self.jd_end})")
        return jd

    def _ssb(self, body: str, jd: float):
        if body == "earth":
            r, v, a = self._raw("earthmoon", jd)
            rm, vm, am = self._raw("moon", jd)
            k = 1.0 / (1.0 + self.emrat)
            return r - k * rm, v - k * vm, a - k * am
        if body not in BODIES:
            raise KeyError(f"body {body!r} not in DE421; choose from {sorted(BODIES)}")
        return self._raw(BODIES[body], jd)

    def state(self, body: str, t_mjd2000: float, center: str = "sun"):
        """(r km, v km/s, a km/s^2) of body relative to center ('sun' or 'ssb'), ICRF."""
        jd = self._check(t_mjd2000)
        body = body.lower()
        r, v, a = self._ssb(body, jd)
        if center == "sun":
            rs, vs, as_ = self._raw("sun", jd)
            r, v, a = r - rs, v - vs, a - as_
        elif center != "ssb":
            raise ValueError(f"center must be 'sun' or 'ssb', got {center!r}")
        return r, v / DAY_S, a / DAY_S ** 2


_INSTANCE: DE421 | None = None
_INSTANCE_LOCK = threading.Lock()


def ephemeris() -> DE421:
    global _INSTANCE
    with _INSTANCE_LOCK:
        if _INSTANCE is None:
            _INSTANCE = DE421()
    return _INSTANCE


def planet_state(body: str, t_mjd2000: float, center: str = "sun"):
    """Heliocentric (default) ICRF r [km], v [km/s], a [km/s^2] of a DE421 body."""
    return ephemeris().state(body, t_mjd2000, center)
