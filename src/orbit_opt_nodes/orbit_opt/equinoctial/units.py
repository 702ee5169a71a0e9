"""Canonical units of paper 000 (section 5): 1 DU = R_E = 6378.136 km, mu = 1 DU^3/TU^2."""
from __future__ import annotations

import math
from dataclasses import dataclass

from orbit_opt.constants import MU_EARTH_KM3_S2

DU_KM = 6378.136               # paper 000 section 5: 1 DU = R_E = 6378.136 km

@dataclass(frozen=True)
class CanonicalUnits:
    mu_km3_s2: float = MU_EARTH_KM3_S2
    du_km: float = DU_KM

    @property
    def tu_s(self) -> float:
        """Time unit [s] such that mu = 1 DU^3/TU^2 (806.81 s for the Earth)."""
        return math.sqrt(self.du_km ** 3 / self.mu_km3_s2)

    @property
    def vu_km_s(self) -> float:
        return self.du_km / self.tu_s

    def accel_m_s2_to_canonical(self, a_m_s2: float) -> float:
        return a_m_s2 / 1000.0 * self.tu_s ** 2 / self.du_km

    def speed_m_s_to_canonical(self, v_m_s: float) -> float:
        return v_m_s / 1000.0 * self.tu_s / self.du_km

    def time_s_to_canonical(self, t_s: float) -> float:
        return t_s / self.tu_s

    def time_canonical_to_s(self, t_tu: float) -> float:
        return t_tu * self.tu_s
