"""Single shooting for one leg (paper 001 section 3.1, eqs. 19-23), fixed t0 and t_f.

Unknowns xi = lambda(t0): [lambda_r; lambda_v] (6) for the energy problem, plus lambda_m (7)
for the fuel problems. Initial conditions (eq. 19-20): r(t0) = r_b(t0), m(t0) = m0,
v(t0) = v_b(t0) + v_inf u, where the unit vector u is either given or follows from the
transversality condition of a free direction at fixed |v_inf|: u = -lambda_v(t0)/|lambda_v(t0)|
(the primer vector's direction). Final constraints (eqs. 22-23, rendezvous):
r(t_f) - r_b(t_f) = 0, v(t_f) - v_b(t_f) = 0 and, for the fuel problems, lambda_m(t_f) = 0.

Newton: MINPACK hybrid (shooting/newton.hybrid) on forward-difference Jacobians of the exact
propagation (see integrators.py for why differences). Everything here is in internal units
(scaling.Scaling); LegProblem is physical.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from orbit_opt.constants import (
    AU_KM,  # IAU 2012; DE421's own AU differs by 0.3 m, irrelevant here
    G0_M_S2,
)
from orbit_opt.dynamics import cartesian
from orbit_opt.interplanetary.scaling import Scaling
from orbit_opt.propagation.cartesian import LegPropagator, Propagation
from orbit_opt.shooting import newton


class LegProblemError(ValueError):
    """A LegProblem field is invalid; the message names the field."""


@dataclass(frozen=True)
class LegProblem:
    """One leg between two fixed epochs, physical units (km, km/s, kg, s, N)."""
    r0_km: tuple
    v0_body_km_s: tuple          # velocity of the departure body (or point) at t0
    rf_km: tuple
    vf_km_s: tuple               # rendezvous: velocity of the target at t_f
    tof_s: float
    m0_kg: float
    thrust_n: float
    isp_s: float
    mu_km3_s2: float
    g0_m_s2: float = G0_M_S2
    vinf0_km_s: float = 0.0
    vinf0_direction: tuple | None = None   # None: from transversality (-lambda_v(t0))
    gravity: str = "two_body"
    length_km: float = AU_KM
    tol: float = 1e-13

    def __post_init__(self):
        for name in ("r0_km", "v0_body_km_s", "rf_km", "vf_km_s"):
            v = np.asarray(getattr(self, name), float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise LegProblemError(f"{name} must be 3 finite numbers, got {getattr(self, name)!r}")
        for name in ("tof_s", "m0_kg", "thrust_n", "isp_s", "mu_km3_s2", "g0_m_s2",
                     "length_km", "tol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise LegProblemError(f"{name} must be a positive finite number, got {v!r}")
        if not (math.isfinite(self.vinf0_km_s) and self.vinf0_km_s >= 0):
            raise LegProblemError(f"vinf0_km_s must be >= 0, got {self.vinf0_km_s!r}")
        if self.vinf0_direction is not None:
            d = np.asarray(self.vinf0_direction, float)
            if d.shape != (3,) or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
                raise LegProblemError("vinf0_direction must be a non-zero 3-vector or None")
        if self.gravity not in cartesian.GRAVITY:
            raise LegProblemError(f"gravity must be one of {sorted(cartesian.GRAVITY)}")

    @property
    def scaling(self) -> Scaling:
        return Scaling(self.length_km, self.mu_km3_s2, self.m0_kg)


@dataclass
class ShootResult:
    z: np.ndarray
    residual: np.ndarray
    converged: bool
    nfev: int
    propagation: Propagation | None = None

    @property
    def residual_norm(self) -> float:
        return float(np.linalg.norm(self.residual))


@dataclass
class Shooter:
    """Residual and Newton solve of one leg for one throttle law (internal units)."""
    problem: LegProblem
    law: str
    p: float = 1.0
    direction: np.ndarray | None = None   # override of the v_inf direction (None: problem's)
    ftol: float = 1e-10
    fd_step: float = 1e-7
    _prop: LegPropagator = field(init=False, repr=False)

    def __post_init__(self):
        pb = self.problem
        s = pb.scaling
        self.sc = s
        self.thrust = s.thrust(pb.thrust_n)
        self.c = s.exhaust_speed(pb.isp_s, pb.g0_m_s2)
        self.tf = pb.tof_s / s.tu_s
        self.r0 = np.asarray(pb.r0_km, float) / s.length_km
        self.vb0 = np.asarray(pb.v0_body_km_s, float) / s.vu_km_s
        self.vinf = pb.vinf0_km_s / s.vu_km_s
        self.target = np.concatenate([np.asarray(pb.rf_km, float) / s.length_km,
                                      np.asarray(pb.vf_km_s, float) / s.vu_km_s])
        self._prop = LegPropagator(pb.gravity, self.law, pb.tol, 1.0, self.thrust, self.c,
                                   self.p)
        self.n = 6 if self.law.startswith("energy") else 7

    @property
    def propagator(self) -> LegPropagator:
        return self._prop

    def set_p(self, p: float):
        self.p = p
        self._prop.set_p(p)

    def vinf_direction(self, z) -> np.ndarray:
        d = self.direction if self.direction is not None else self.problem.vinf0_direction
        if d is not None:
            d = np.asarray(d, float)
            return d / np.linalg.norm(d)
        lv = np.asarray(z[3:6], float)
        n = np.linalg.norm(lv)
        if n == 0.0:   # zero costates: no primer yet; along the body's velocity
            return self.vb0 / np.linalg.norm(self.vb0)
        return -lv / n

    def initial_state(self, z) -> np.ndarray:
        z = np.asarray(z, float)
        lam_m = z[6] if self.n == 7 else 0.0
        v0 = self.vb0 + self.vinf * self.vinf_direction(z)
        return np.concatenate([self.r0, v0, [1.0], z[0:6], [lam_m]])

    def residual(self, z, t_grid=None) -> tuple[np.ndarray, Propagation]:
        pr = self._prop.propagate(self.initial_state(z), self.tf, t_grid)
        if not pr.ok:
            return np.full(self.n, 1e3), pr
        F = pr.y[0:6] - self.target
        if self.n == 7:
            F = np.concatenate([F, [pr.y[13]]])
        return F, pr

    def solve(self, z0, max_nfev: int = 60) -> ShootResult:
        """MINPACK hybrj from z0 (shooting/newton.hybrid: F and J apart)."""
        z0 = np.asarray(z0, float)[: self.n]
        count = [0]

        def residual(z):
            count[0] += 1
            F, pr = self.residual(z)
            return F, pr.ok

        z = newton.hybrid(residual, z0, max_nfev=max_nfev, step=self.fd_step, floor=0.1)
        F, pr = self.residual(z)
        ok = bool(pr.ok and np.linalg.norm(F) < self.ftol)
        return ShootResult(z, F, ok, count[0] + 1, pr)
