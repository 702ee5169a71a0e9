"""The low-thrust spacecraft of paper 001's problems (two-body and CR3BP alike).

Paper 000's problems give the exhaust velocity itself (c = 3922.6 m/s, section 5.1), not Isp,
and keep their own `spacecraft` section (equinoctial.problem), which is also the
`orbit_opt_msgs/Spacecraft` message: converting c to Isp and back would round it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from orbit_opt.constants import G0_M_S2
from orbit_opt.errors import ProblemError


@dataclass(frozen=True)
class Spacecraft:
    """Initial mass m0 [kg], maximum thrust T_max [N] and specific impulse Isp [s] with the
    standard gravity g0 [m/s^2] it is quoted with; c = Isp g0 is the exhaust velocity.

    Parameters
    ----------
    m0_kg : float
        Initial mass m0 [kg].
    thrust_n : float
        Maximum thrust T_max [N].
    isp_s : float
        Specific impulse Isp [s].
    g0_m_s2 : float, optional
        Standard gravity the Isp is quoted with [m/s^2]; default G0_M_S2 = 9.80665.

    Raises
    ------
    ProblemError
        When a field is not a positive finite number (a bool is not a number here).
    """
    m0_kg: float
    thrust_n: float
    isp_s: float
    g0_m_s2: float = G0_M_S2

    def __post_init__(self):
        for name in ("m0_kg", "thrust_n", "isp_s", "g0_m_s2"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v <= 0:
                raise ProblemError(f"spacecraft.{name} must be a positive finite number, "
                                   f"got {v!r}")

    @property
    def exhaust_velocity_m_s(self) -> float:
        """c = Isp g0 [m/s]."""
        return self.isp_s * self.g0_m_s2
