"""Internal units of the indirect solver, and the conversions at its boundary.

Length unit L (AU for interplanetary legs), time unit TU = sqrt(L^3 / mu) so that mu = 1,
mass unit M (the leg's initial mass). Cost J' = J / M with J = (T_max / c) int u dt in kg,
so the costates convert as lambda_r = lambda_r' M / L [kg/km], lambda_v = lambda_v' M TU / L
[kg s/km], lambda_m = lambda_m' (dimensionless); rho = 1 - c |lambda_v| / m - lambda_m is
the same number in both sets. H' (M / TU) -> H = H' M / TU [kg/s].
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Scaling:
    length_km: float
    mu_km3_s2: float
    mass_kg: float

    @property
    def tu_s(self) -> float:
        return math.sqrt(self.length_km ** 3 / self.mu_km3_s2)

    @property
    def vu_km_s(self) -> float:
        return self.length_km / self.tu_s

    @property
    def au_km_s2(self) -> float:
        return self.length_km / self.tu_s ** 2

    def thrust(self, thrust_n: float) -> float:
        """T_max [N] -> M L / TU^2."""
        return thrust_n / 1000.0 / (self.mass_kg * self.au_km_s2)

    def exhaust_speed(self, isp_s: float, g0_m_s2: float) -> float:
        """c = Isp g0 -> L / TU."""
        return isp_s * g0_m_s2 / 1000.0 / self.vu_km_s

    def state_to_internal(self, x):
        """[r km, v km/s, m kg] -> internal."""
        x = np.asarray(x, float)
        return np.concatenate([x[0:3] / self.length_km, x[3:6] / self.vu_km_s,
                               x[6:7] / self.mass_kg])

    def state_to_physical(self, y):
        y = np.asarray(y, float)
        return np.concatenate([y[0:3] * self.length_km, y[3:6] * self.vu_km_s,
                               y[6:7] * self.mass_kg])

    def costate_to_physical(self, lam):
        lam = np.asarray(lam, float)
        return np.concatenate([lam[0:3] * self.mass_kg / self.length_km,
                               lam[3:6] * self.mass_kg * self.tu_s / self.length_km,
                               lam[6:7]])

    def costate_to_internal(self, lam):
        lam = np.asarray(lam, float)
        return np.concatenate([lam[0:3] * self.length_km / self.mass_kg,
                               lam[3:6] * self.length_km / (self.mass_kg * self.tu_s),
                               lam[6:7]])

    def hamiltonian_to_physical(self, h: float) -> float:
        return h * self.mass_kg / self.tu_s
