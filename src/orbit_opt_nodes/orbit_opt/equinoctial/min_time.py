"""Minimum-time extremals (thrust always on), their continuation (in thrust, on the target
orbit) and the fixed-time min-fuel families that leave them.

A single powered arc from departure to arrival is what paper 000 reports for transfer 4
(10651 s at 1000 N) and for the 10 N case (12.71 d). The mass costate does not act on the
state or on lambda1..6, so such a trajectory is fixed by lambda1..6 and t_f alone; it is the
minimum-time problem (Pontryagin with lambda0 >= 0, H = -lambda0). Read as a min-fuel extremal
(paper 000's formulation) the same trajectory needs lambda7 with H_f = 0, which pins
lambda7_f = -c lambda0 / u_max, and S > 0 on the whole arc, which is checked, not assumed.

Two layouts (times in TU, costates unit norm):
- free departure longitude: z = [lambda1..5_0, x6_0, t_f], lambda6_0 = 0 (transversality);
- fixed departure longitude x6_0: z = [lambda1..6_0, t_f]. With x6_0 free the optimum over
  the departure longitude folds as revolutions are added (measured at 10 N, s = 0.048 on the
  target path); held fixed, the same continuation runs through to the real target.
Residuals: [psi, lambda_i,f of the free final elements, |lambda_0| - 1].
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import heyoka as hy
import numpy as np
from scipy.optimize import least_squares

from orbit_opt.dynamics.equinoctial import PAR_C, PAR_THROTTLE, PAR_U_MAX
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.equinoctial.elements import classical_to_mee, mee_to_classical
from orbit_opt.equinoctial.families import with_thrust
from orbit_opt.equinoctial.fixed_structure import (
    StructuredShooting,
    solve_checked,
    trace_tf_arclength,
)
from orbit_opt.equinoctial.problem import Problem
from orbit_opt.propagation import equinoctial_integrators, stepping
from orbit_opt.propagation.equinoctial import GuardSettings

_TIME_LIMIT = hy.taylor_outcome.time_limit
_FAIL = 10.0


@dataclass
class MinTimePoint:
    z: np.ndarray
    x6_0: float
    tf_s: float
    residual_norm: float
    x7f: float
    lambda0: float            # > 0 for a minimum (H = -lambda0 along the arc)
    lambda6_0: float          # 0 on a free-departure extremal
    s_fuel_min: float         # min of the min-fuel switching function on the arc (> 0 needed)
    s_fuel_min_t_s: float
    chi: np.ndarray           # min-fuel chi [lambda1..5, lambda7, x6_0, t_f s] (free departure)

    @property
    def is_min_fuel_extremal(self) -> bool:
        return self.s_fuel_min > 0.0 and abs(self.lambda6_0) < 1e-8


class MinTimeShooting:
    def __init__(self, problem: Problem, tol: float = 1e-12, *, x6_0: float | None = None,
                 target_mee=None, guards: GuardSettings = GuardSettings(max_steps=200000)):
        self.problem = problem.with_unit_costate()
        self.ev = TransferEvaluator(self.problem, tol=tol, guards=guards)
        if target_mee is not None:       # an intermediate target (continuation on the orbit)
            self.ev.target_mee = np.asarray(target_mee, float)
        self.tu = self.problem.units.tu_s
        self.x6_fixed = None if x6_0 is None else float(x6_0)
        self._ta = copy.copy(equinoctial_integrators.mee_integrator_scheduled(
            tol, guards.mass_floor, guards.p_floor))
        self._ta.pars[PAR_U_MAX] = self.problem.u_max
        self._ta.pars[PAR_C] = self.problem.c
        self._ta.pars[PAR_THROTTLE] = 1.0
        self._diag = equinoctial_integrators.mee_diagnostics()
        self.max_steps = guards.max_steps

    @property
    def free_departure(self) -> bool:
        return self.x6_fixed is None

    def split(self, z):
        """(lambda1..6_0, x6_0, t_f TU) from the unknowns."""
        z = np.asarray(z, float)
        if self.free_departure:
            return np.r_[z[:5], 0.0], float(z[5]), float(z[6])
        return z[:6].copy(), self.x6_fixed, float(z[6])

    def initial_state(self, z) -> np.ndarray:
        lam, x6, _ = self.split(z)
        y = np.empty(14)
        y[:5] = self.ev.x0_mee[:5]
        y[5] = x6
        y[6] = 1.0
        y[7:13] = lam
        y[13] = 0.0          # lambda7 does not act on the trajectory; integrated for lambda0
        return y

    def propagate(self, z, grid_tu=None):
        _, _, tf = self.split(z)
        if not (np.isfinite(tf) and tf > 0):
            return None
        ta = self._ta
        ta.time = 0.0
        ta.state[:] = self.initial_state(z)
        if grid_tu is not None:
            out = stepping.propagate_grid(ta, grid_tu, self.max_steps)
            return out[-1] if out[0] == _TIME_LIMIT else None
        oc = ta.propagate_until(tf, max_steps=self.max_steps)[0]
        if oc != _TIME_LIMIT or not np.all(np.isfinite(ta.state)):
            return None
        return np.array(ta.state)

    def residuals(self, z) -> np.ndarray:
        y = self.propagate(z)
        if y is None:
            return np.full(self.ev.n_residuals, _FAIL)   # 6 end conditions + the norm
        x, lam = y[:7], y[7:]
        ev = self.ev
        r = [x[i] - ev.target_mee[i] for i in range(6) if ev.constrained[i]]
        r += [lam[i] for i in range(6) if not ev.constrained[i]]
        lam0, _, _ = self.split(z)
        norm = lam0[:5] if self.free_departure else lam0
        r.append(np.linalg.norm(norm) - 1.0)
        return np.array(r, float)

    def solve(self, z0, max_nfev: int = 300) -> MinTimePoint:
        r = least_squares(self.residuals, np.asarray(z0, float), jac=self._jacobian,
                          method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=max_nfev)
        return self.point(r.x)

    def _jacobian(self, z, step: float = 1e-9):
        # Forward differences with a step of at least `step`: MINPACK's own steps are relative
        # to |z_j| and vanish for lambda6_0 ~ 1e-17, which stalls the solver.
        r0 = self.residuals(z)
        J = np.empty((len(r0), len(z)))
        for j in range(len(z)):
            h = step * max(1.0, abs(z[j]))
            zj = np.array(z, float)
            zj[j] += h
            J[:, j] = (self.residuals(zj) - r0) / h
        return J

    def point(self, z) -> MinTimePoint:
        z = np.asarray(z, float)
        lam, x6, tf = self.split(z)
        res = float(np.linalg.norm(self.residuals(z)))
        y_f = self.propagate(z)
        u, c = self.problem.u_max, self.problem.c
        if y_f is None:
            nan = float("nan")
            return MinTimePoint(z, x6, tf * self.tu, res, nan, nan, lam[5], nan, nan, None)
        d = self._diag(y_f, pars=[0.0, c, 0.0])
        h0, btl = float(d[2]), float(np.linalg.norm(d[3:6]))
        lambda0 = -(h0 - u * btl / y_f[6])       # H_time + lambda0 = 0 with lambda7_f = 0
        # lambda7 of the min-fuel reading: shifted so that H_f = 0 (lambda7_f = -c lambda0 / u)
        lam7_shift = -float(y_f[13]) - c * lambda0 / u
        s_min, t_min = self._s_fuel_min(z, lam7_shift)
        raw = np.r_[lam[:5], lam7_shift]
        chi = np.r_[raw / np.linalg.norm(raw), x6, tf * self.tu]
        return MinTimePoint(z, x6, tf * self.tu, res, float(y_f[6]), float(lambda0),
                            float(lam[5]), s_min, t_min, chi)

    def on_arc(self, z, lam7_0: float = 0.0, n: int = 4000):
        """(grid TU, states, diagnostics [H, S, H0, btl] at full thrust) on n points of the
        arc, with lambda7 started at lam7_0 (it does not act on the trajectory)."""
        _, _, tf = self.split(z)
        grid = np.linspace(0.0, tf, n)
        ys = self.propagate(z, grid)
        if ys is None:
            return grid, None, None
        ys = ys.copy()
        ys[:, 13] += lam7_0
        pars = np.array([[self.problem.u_max], [self.problem.c], [1.0]])
        d = self._diag(ys.T.copy(), pars=np.repeat(pars, n, axis=1))
        return grid, ys, d

    def _s_fuel_min(self, z, lam7_shift: float):
        """Minimum over the arc's interior of S = |B^T lambda|/x7 + lambda7/c (min-fuel
        reading, lambda7 shifted), with the costate scaled as in chi (unit [l1..5, l7])."""
        grid, ys, d = self.on_arc(z, lam7_shift)
        if ys is None:
            return float("nan"), float("nan")
        s = d[1]
        scale = np.linalg.norm(np.r_[ys[0, 7:12], ys[0, 13]])
        k = 1 + int(np.argmin(s[1:-1]))
        return float(s[k] / scale), float(grid[k] * self.tu)

    def fuel_start(self, z) -> tuple[np.ndarray, float]:
        """Where the fixed-time min-fuel family leaves this min-time extremal.

        Returns (chi, t_s): chi with lambda7 shifted so that the min-fuel switching function
        S = |B^T lambda|/x7 + lambda7/c touches 0 at its interior minimum t_s (lambda7_f < 0
        because S > 0 on a min-time arc when lambda7_f = 0). For t_f a little above this
        t_f the min-fuel extremal coasts briefly around t_s. Free-departure layout only
        (chi has lambda6_0 = 0)."""
        if not self.free_departure:
            raise ValueError("fuel_start needs the free-departure layout")
        lam, x6, tf = self.split(z)
        lam7_time0 = -float(self.propagate(z)[13])          # lambda7(t_f) = 0
        grid, _, d = self.on_arc(z, lam7_time0)
        S = d[1]
        k = 1 + int(np.argmin(S[1:-1]))
        raw = np.r_[lam[:5], lam7_time0 - self.problem.c * float(S[k])]
        return np.r_[raw / np.linalg.norm(raw), x6, tf * self.tu], float(grid[k] * self.tu)

    def radius_range_km(self, z, n: int = 20001) -> tuple[float, float]:
        """(min, max) distance from the centre along the arc, km (no altitude constraint is
        imposed by the problem; this says whether the path clears the Earth)."""
        _, _, tf = self.split(z)
        ys = self.propagate(z, np.linspace(0.0, tf, n))
        p, f, g, L = ys[:, 0], ys[:, 1], ys[:, 2], ys[:, 5]
        r = p / (1.0 + f * np.cos(L) + g * np.sin(L)) * self.problem.du_km
        return float(r.min()), float(r.max())

    def revolutions(self, z) -> float:
        _, x6, _ = self.split(z)
        return float((self.propagate(z)[5] - x6) / (2 * np.pi))

    # ---- layouts ------------------------------------------------------------------------------
    def fixed_departure_z(self, z) -> np.ndarray:
        """The same extremal's unknowns in the fixed-departure layout (x6_0 = its own)."""
        lam, _, tf = self.split(z)
        return np.r_[lam / np.linalg.norm(lam), tf]


def target_path(problem: Problem, s: float, path: str = "edelbaum") -> np.ndarray:
    """Target MEE a fraction s of the way from the initial to the final orbit; the final
    longitude stays free.

    "edelbaum": a and i along Edelbaum's optimal low-thrust circle-to-circle transfer (the
    plane change comes late, at low speed), s = fraction of its delta-v; e, argp and RAAN
    linear. The targets are then near-prefixes of the optimal many-revolution transfer, and
    the min-time branch followed from a short transfer stays the efficient one.
    "linear": p, f, g, h, k linear in s (the branch drifts to an inefficient one at 10 N).
    """
    ev = TransferEvaluator(problem)
    if path == "linear":
        t = ev.x0_mee + s * (ev.target_mee - ev.x0_mee)
        t[5] = 0.0
        return t
    if path != "edelbaum":
        raise ValueError(f"unknown target path {path!r}")
    a0, e0, i0, raan0, w0, _ = mee_to_classical(ev.x0_mee)
    a1, e1, i1, raan1, w1, _ = mee_to_classical(ev.target_mee)
    v0, v1 = 1.0 / np.sqrt(a0), 1.0 / np.sqrt(a1)        # mu = 1
    half = 0.5 * np.pi * (i1 - i0)
    beta0 = np.arctan2(np.sin(half), v0 / v1 - np.cos(half))
    dv_total = np.sqrt(v0 * v0 + v1 * v1 - 2.0 * v0 * v1 * np.cos(half))
    dv = s * dv_total
    v = np.sqrt(v0 * v0 - 2.0 * v0 * dv * np.cos(beta0) + dv * dv)
    i = i0 + (2.0 / np.pi) * (np.arctan((dv - v0 * np.cos(beta0)) / (v0 * np.sin(beta0)))
                              + 0.5 * np.pi - beta0)
    lerp = lambda x0, x1: x0 + s * (x1 - x0)
    # e, RAAN and the periapsis longitude linear (argp alone is ill-defined as e -> 0)
    lon0, lon1 = raan0 + w0, raan1 + w1
    e = lerp(e0, e1)
    raan = lerp(raan0, raan1)
    t = classical_to_mee(1.0 / (v * v), e, i, raan, lerp(lon0, lon1) - raan, 0.0)
    t[5] = 0.0
    return t


def continue_min_time(problem: Problem, z0, thrust_end_n: float, *, x6_0: float | None = None,
                      tol: float = 1e-12, **kw):
    """Continue a min-time extremal from problem's thrust to thrust_end_n (log steps; t_f
    scaled by the thrust, since t_f T is nearly constant along the family)."""
    def make(thrust):
        return MinTimeShooting(with_thrust(problem, thrust), tol, x6_0=x6_0)
    return _continue(make, z0, problem.spacecraft.max_thrust_n, thrust_end_n,
                     tf_weight=lambda t: t, **kw)


def continue_target(problem: Problem, z0, s_start: float, s_end: float = 1.0, *,
                    x6_0: float | None = None, tol: float = 1e-12, path: str = "edelbaum", **kw):
    """Continue a min-time extremal in the target orbit, from target_path(s_start) to
    target_path(s_end): from a short transfer that a multistart finds to the real one, the
    number of revolutions growing smoothly (log steps in s; t_f scaled by 1/s)."""
    def make(s):
        return MinTimeShooting(problem, tol, x6_0=x6_0, target_mee=target_path(problem, s, path))
    return _continue(make, z0, s_start, s_end, tf_weight=lambda s: 1.0 / s, **kw)


def _continue(make, z0, p_start: float, p_end: float, *, tf_weight, dlog: float = 0.03,
              max_dlog: float = 0.15, min_dlog: float = 1e-5, accept: float = 1e-10,
              on_point=None, max_points: int = 5000):
    """Natural-parameter continuation in log(p) with a secant predictor on z (t_f weighted
    by tf_weight(p)). Returns ([(p, MinTimePoint)], stop reason)."""
    on = on_point or (lambda p, pt: None)
    sign = np.sign(np.log(p_end / p_start))
    step = sign * abs(dlog)

    def scaled(z, p):
        v = np.array(z, float)
        v[-1] *= tf_weight(p)
        return v

    pt = make(p_start).solve(z0)
    if not pt.residual_norm <= accept:
        return [], f"start point does not converge (residual {pt.residual_norm:.1e})"
    out = [(p_start, pt)]
    on(p_start, pt)
    hist = [(np.log(p_start), scaled(pt.z, p_start))]
    p = p_start
    while sign * (np.log(p_end) - np.log(p)) > 1e-12 and len(out) < max_points:
        lp = np.log(p) + step
        if sign * (lp - np.log(p_end)) > 0:
            lp = np.log(p_end)
        if len(hist) >= 2:
            (a, va), (b, vb) = hist[-2], hist[-1]
            v = vb + (vb - va) * (lp - b) / (b - a)
        else:
            v = hist[-1][1].copy()
        pn = float(np.exp(lp))
        v[-1] /= tf_weight(pn)
        pt = make(pn).solve(v, max_nfev=200)
        if not pt.residual_norm <= accept:
            step /= 2.0
            if abs(step) < min_dlog:
                return out, f"corrector failed beyond {p:.6g} (fold?)"
            continue
        p = pn
        out.append((p, pt))
        on(p, pt)
        hist.append((lp, scaled(pt.z, p)))
        step = sign * min(abs(step) * 1.3, max_dlog)
    return out, "reached the end" if len(out) < max_points else "max points"


def multistart_samples(sh: MinTimeShooting, tf_range_s, n_samples: int, seed: int) -> np.ndarray:
    """Random starts z = [unit lambda1..5, x6_0, t_f TU] (free-departure layout), seeded."""
    rng = np.random.default_rng(seed)
    lo, hi = (t / sh.tu for t in tf_range_s)
    rows = []
    for _ in range(n_samples):
        lam = rng.normal(size=5)
        rows.append(np.r_[lam / np.linalg.norm(lam), rng.uniform(-np.pi, np.pi), rng.uniform(lo, hi)])
    return np.array(rows)


def min_time_window_s(problem: Problem) -> tuple[float, float]:
    """t_f range searched for min-time transfers: 30-99 % of the time the propellant lasts at
    full thrust (m0 c / T), so every sample can still reach the target."""
    sc = problem.spacecraft
    burn_s = sc.initial_mass_kg * sc.exhaust_velocity_m_s / sc.max_thrust_n
    return 0.3 * burn_s, 0.99 * burn_s


def distinct_normal(points, accept: float = 1e-10) -> list:
    """The converged normal (lambda0 > 0) extremals, distinct in t_f (1e-3 relative) or in
    departure longitude (1e-6 rad), in the order given (first kept), then shortest first.
    points: objects with residual_norm, lambda0, tf_s, x6_0."""
    found = []
    for p in points:
        if not (p.residual_norm <= accept and p.lambda0 > 0):
            continue
        if all(abs(p.tf_s - q.tf_s) > 1e-3 * q.tf_s or
               abs(np.angle(np.exp(1j * (p.x6_0 - q.x6_0)))) > 1e-6 for q in found):
            found.append(p)
    return sorted(found, key=lambda p: p.tf_s)


def multistart(sh: MinTimeShooting, tf_range_s, *, n_samples: int = 400, n_solve: int = 30,
               seed: int = 1, accept: float = 1e-10) -> list[MinTimePoint]:
    """Free-departure min-time extremals from no initial guess: sample unit costates,
    departure longitudes and t_f, solve from the n_solve best, keep the distinct normal
    (lambda0 > 0) extremals, shortest first. (The pipeline runs the same three steps with the
    samples and the solves spread over its evaluators.)"""
    if not sh.free_departure:
        raise ValueError("multistart needs the free-departure layout")
    rows = multistart_samples(sh, tf_range_s, n_samples, seed)
    norms = [float(np.linalg.norm(sh.residuals(z))) for z in rows]
    order = np.argsort(norms, kind="stable")[:n_solve]
    return distinct_normal([sh.solve(rows[i]) for i in order], accept)


def min_fuel_family(problem: Problem, pt: MinTimePoint, *, delta_s: float = 5.0,
                    tol: float = 1e-12, **trace_kw):
    """The fixed-time min-fuel family that leaves a free-departure min-time extremal.

    At t_f = t_min + delta_s the min-fuel extremal is the min-time one with a coast of about
    2 delta_s where S touches 0 (fuel_start); from there trace_tf_arclength walks t_f up,
    through folds and arc births and deaths. Returns (points, stop reason) as it does."""
    sh = MinTimeShooting(problem, tol)
    chi, t_s = sh.fuel_start(pt.z)
    tf1 = float(chi[7]) + delta_s
    ss = StructuredShooting(problem, tol, free_time=False, tf_s=tf1)
    u0 = ss.pack(chi[:7], tf1 / ss.tu, np.array([t_s - delta_s, t_s + delta_s]) / ss.tu)
    start = solve_checked(ss, u0, trace_kw.get("accept", 1e-10))
    if start is None:
        return [], "no min-fuel extremal with one short coast next to the min-time one"
    # the start's structure as solved: an event-based re-derivation can miss the short coast
    return trace_tf_arclength(problem, start.chi, direction=1.0, tol=tol, u0=start.u,
                              **trace_kw)


def free_time_from(problem: Problem, tf_s: float, u_fixed, tol: float = 1e-13):
    """Free-time structured extremal (H_f = 0) from a fixed-time point of a family near
    its H = 0 end (u_fixed in the fixed-time layout)."""
    sh = StructuredShooting(problem, tol, free_time=True)
    u = np.asarray(u_fixed, float)
    return sh.solve(np.r_[u[:7], tf_s / sh.tu, u[7:]])
