"""The low-thrust spacecraft of paper 001's problems (two-body and CR3BP alike).

Paper 000's problems give the exhaust velocity itself (c = 3922.6 m/s, section 5.1), not Isp,
and keep their own `spacecraft` section (equinoctial.problem), which is also the
`orbit_opt_msgs/Spacecraft` message: converting c to Isp and back would round it.
"""
from __future__ import annotations

from pydantic.dataclasses import dataclass

from orbit_opt.constants import G0_M_S2
from orbit_opt.schema import SECTION, Positive, checked


@checked("spacecraft")
@dataclass(config=SECTION, frozen=True)
class Spacecraft:
    """Initial mass m0 [kg], maximum thrust T_max [N] and specific impulse Isp [s] with the
    standard gravity g0 [m/s^2] it is quoted with; c = Isp g0 is the exhaust velocity.

    Raises
    ------
    ProblemError
        (schema.FieldError) when a field is not a positive finite number (a bool or a string
        is not a number here), naming it: "spacecraft.thrust_n: ...".
    """
    m0_kg: Positive
    """Initial mass m0 [kg]."""
    thrust_n: Positive
    """Maximum thrust T_max [N]."""
    isp_s: Positive
    """Specific impulse Isp [s]."""
    g0_m_s2: Positive = G0_M_S2
    """Standard gravity the Isp is quoted with [m/s^2]; default 9.80665."""

    @property
    def exhaust_velocity_m_s(self) -> float:
        """c = Isp g0 [m/s]."""
        return self.isp_s * self.g0_m_s2
