"""Earth-Moon CR3BP constants (paper 001 section 5.1) and the libration points.

Nondimensional units (Szebehely 1967): length unit L = Earth-Moon distance, mass unit
m_E + m_M, time unit 1/omega with omega the Moon's angular rate, so mu = m_M / (m_E + m_M)
(eq. 35) and the primaries sit at x = -mu (Earth) and x = 1 - mu (Moon).

Sources of the default numbers:
- mu = 1 / (1 + EMRAT) with EMRAT = 81.30056, the Earth/Moon mass ratio of JPL DE405.
  This gives mu = 0.01215058560962404, the value that reproduces paper 001's Table 9 halo
  periods (2.7459 TU at L1, 3.4086 TU at L2, A_z = 8000 km; see tests/core/cr3bp/test_halo.py).
- L = 384 400 km, the mean Earth-Moon distance used throughout the CR3BP literature.
- Time unit, two choices (the paper does not print its own):
  * "kepler" (default): TU = sqrt(L^3 / (GM_E + GM_M)) = 375 190.26 s, with
    GM_E + GM_M = GMB of DE405 = 0.8997011390199871e-9 AU^3/d^2 (AU = 149 597 870.691 km).
  * "sidereal": TU = sidereal month / (2 pi) = 27.321661 d / (2 pi) = 375 699.8 s. The
    paper's GTO case (section 5.5.2: 77.11 d - 18.89 d = 58.22 d must be its tau_s = 13.39
    TU) implies ~375 670 s, within the rounding of 13.39 (375 530 - 375 810 s) of this one
    and 0.13 % away from the Kepler unit.
  The two differ because a real Moon's mean motion is not sqrt(G(m_E + m_M)/L^3) at L.
  Choose with `earth_moon(time_unit=...)` or build a `SystemConstants` of your own.

Libration points: L1, L2, L3 from Newton's method on the collinear equilibrium condition
(the quintic in the distance gamma to the nearer primary); L4, L5 at the apexes of the
equilateral triangles (x = 1/2 - mu, y = +-sqrt(3)/2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from orbit_opt.constants import DAY_S

EMRAT_DE405 = 81.30056                              # Earth/Moon mass ratio, JPL DE405 header
AU_DE405_KM = 149597870.691
GMB_DE405_AU3_D2 = 0.8997011390199871e-9            # GM of the Earth-Moon barycentre
GM_EARTH_MOON_KM3_S2 = GMB_DE405_AU3_D2 * AU_DE405_KM ** 3 / DAY_S ** 2   # 403 503.235
L_EARTH_MOON_KM = 384400.0
SIDEREAL_MONTH_DAYS = 27.321661

LIBRATION_POINTS = ("L1", "L2", "L3", "L4", "L5")


@dataclass(frozen=True)
class SystemConstants:
    """A CR3BP system: mass parameter mu (eq. 35), length unit [km] and time unit [s].

    Parameters
    ----------
    mu : float
        m2 / (m1 + m2), in (0, 0.5).
    length_km : float
        Length unit L [km] (the primaries' distance).
    time_s : float
        Time unit TU [s].
    name : str, optional
        A label (e.g. "earth-moon/kepler").

    Raises
    ------
    ValueError
        When a number is not positive and finite, or mu >= 0.5.
    """
    mu: float
    length_km: float
    time_s: float
    name: str = "custom"

    def __post_init__(self):
        for field_name in ("mu", "length_km", "time_s"):
            v = getattr(self, field_name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"SystemConstants.{field_name} must be a positive finite "
                                 f"number, got {v!r}")
        if not self.mu < 0.5:
            raise ValueError(f"SystemConstants.mu must be < 0.5 (m2 is the smaller primary), "
                             f"got {self.mu!r}")

    @property
    def speed_km_s(self) -> float:
        """Velocity unit L / TU [km/s] (1.0245 km/s for the Earth-Moon Kepler unit)."""
        return self.length_km / self.time_s

    @property
    def accel_m_s2(self) -> float:
        """Acceleration unit L / TU^2 [m/s^2], for converting T_max / m."""
        return self.length_km * 1000.0 / self.time_s ** 2

    def thrust(self, sc) -> float:
        """A spacecraft's T_max in m0 L / TU^2.

        Parameters
        ----------
        sc : Spacecraft
            thrust_n [N], m0_kg [kg].

        Returns
        -------
        float
            T_max / m0 in L / TU^2.
        """
        return sc.thrust_n / sc.m0_kg / self.accel_m_s2

    def exhaust_velocity(self, sc) -> float:
        """A spacecraft's c = Isp g0 in L / TU.

        Parameters
        ----------
        sc : Spacecraft
            isp_s [s], g0_m_s2 [m/s^2].

        Returns
        -------
        float
            c [L/TU].
        """
        return sc.isp_s * sc.g0_m_s2 / 1000.0 / self.speed_km_s

    def days_to_tu(self, days: float) -> float:
        """Days -> TU: a duration `days` [d] as a float [TU]."""
        return days * DAY_S / self.time_s

    def tu_to_days(self, tu: float) -> float:
        """TU -> days: a duration `tu` [TU] as a float [d]."""
        return tu * self.time_s / DAY_S

    def km_to_lu(self, km: float) -> float:
        """km -> L: a length `km` [km] as a float [L]."""
        return km / self.length_km

    def libration_point(self, name: str) -> np.ndarray:
        """Position [x, y, z] (nondimensional, synodic frame) of L1..L5.

        Parameters
        ----------
        name : str
            "L1" .. "L5".

        Returns
        -------
        array (3,)
            The position [L].
        """
        return libration_point(self.mu, name)


def earth_moon(time_unit: str = "kepler") -> SystemConstants:
    """The Earth-Moon system of paper 001; time_unit "kepler" (default) or "sidereal".

    Parameters
    ----------
    time_unit : str, optional
        "kepler": TU = sqrt(L^3 / (GM_E + GM_M)) = 375 190.26 s; "sidereal": sidereal month /
        (2 pi) = 375 699.8 s (module docstring).

    Returns
    -------
    SystemConstants
        mu = 1 / (1 + EMRAT_DE405), L = 384 400 km and the chosen TU.

    Raises
    ------
    ValueError
        For another time_unit.
    """
    mu = 1.0 / (1.0 + EMRAT_DE405)
    if time_unit == "kepler":
        tu = math.sqrt(L_EARTH_MOON_KM ** 3 / GM_EARTH_MOON_KM3_S2)
    elif time_unit == "sidereal":
        tu = SIDEREAL_MONTH_DAYS * DAY_S / (2.0 * math.pi)
    else:
        raise ValueError(f"time_unit must be 'kepler' or 'sidereal', got {time_unit!r}")
    return SystemConstants(mu=mu, length_km=L_EARTH_MOON_KM, time_s=tu,
                           name=f"earth-moon/{time_unit}")


EARTH_MOON = earth_moon("kepler")
EARTH_MOON_SIDEREAL = earth_moon("sidereal")


def _collinear_residual(g: float, mu: float, point: str):
    """f(gamma) = 0 and f'(gamma) for the collinear points.

    gamma is the distance from L1/L2 to the Moon, or from L3 to the Earth. These are the
    quintics of Szebehely (1967), e.g. L1: g^5 - (3-mu) g^4 + (3-2mu) g^3 - mu g^2 + 2mu g - mu.
    """
    if point == "L1":
        c = [1.0, -(3.0 - mu), 3.0 - 2.0 * mu, -mu, 2.0 * mu, -mu]
    elif point == "L2":
        c = [1.0, 3.0 - mu, 3.0 - 2.0 * mu, -mu, -2.0 * mu, -mu]
    else:  # L3, gamma measured from the Earth; m1 = 1 - mu
        c = [1.0, 2.0 + mu, 1.0 + 2.0 * mu, -(1.0 - mu), -2.0 * (1.0 - mu), -(1.0 - mu)]
    return np.polyval(c, g), np.polyval(np.polyder(c), g)


@lru_cache(maxsize=64)
def _collinear_x(mu: float, point: str) -> float:
    # Hill-sphere start (mu/3)^(1/3) for L1/L2, 1 - 7mu/12 for L3: Newton converges from both.
    g = (mu / 3.0) ** (1.0 / 3.0) if point != "L3" else 1.0 - 7.0 * mu / 12.0
    for _ in range(50):
        f, df = _collinear_residual(g, mu, point)
        step = f / df
        g -= step
        if abs(step) < 1e-16:
            break
    else:
        raise RuntimeError(f"Newton on the {point} quintic did not converge (mu={mu})")
    if point == "L1":
        return 1.0 - mu - g
    if point == "L2":
        return 1.0 - mu + g
    return -mu - g


def libration_point(mu: float, name: str) -> np.ndarray:
    """Position [x, y, z] of libration point `name` in L1..L5 for mass parameter mu.

    Parameters
    ----------
    mu : float
        The CR3BP mass parameter.
    name : str
        "L1" .. "L5".

    Returns
    -------
    array (3,)
        The position (synodic, nondimensional).

    Raises
    ------
    ValueError
        For an unknown name.
    """
    if name not in LIBRATION_POINTS:
        raise ValueError(f"libration point must be one of {LIBRATION_POINTS}, got {name!r}")
    if name in ("L1", "L2", "L3"):
        return np.array([_collinear_x(float(mu), name), 0.0, 0.0])
    y = math.sqrt(3.0) / 2.0 * (1.0 if name == "L4" else -1.0)
    return np.array([0.5 - mu, y, 0.0])


def gamma(mu: float, name: str) -> float:
    """Distance from L1/L2 to the Moon (Richardson's gamma_L), nondimensional.

    Parameters
    ----------
    mu : float
        The CR3BP mass parameter.
    name : str
        "L1" or "L2".

    Returns
    -------
    float
        gamma [L].

    Raises
    ------
    ValueError
        For another point.
    """
    if name not in ("L1", "L2"):
        raise ValueError(f"gamma is defined here for L1 and L2 only, got {name!r}")
    return abs(libration_point(mu, name)[0] - (1.0 - mu))
