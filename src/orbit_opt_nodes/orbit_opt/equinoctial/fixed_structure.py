"""Shooting with the switching structure fixed: the switching times are unknowns.

Event-based propagation makes the shooting map kink wherever an arc is born or dies (S touches
0, an arc shrinks to nothing), and Newton stalls there. With the arc sequence fixed
(powered, coast, powered, ..., powered) and the switching times t_1 < ... < t_n as unknowns,
with S(t_k) = 0 as equations, the map is smooth. After a solve, verify() checks S has the sign
of its arc everywhere (the structure is optimal), and the continuation inserts an arc where S
has the wrong sign and removes one that shrinks to nothing.

An initial or final coast is a pure shift (x6_0, t_f) on a free-time extremal, so structures
here start and end powered; t_f is the end of the last powered arc (S(t_f) = 0 <=> H_f = 0).
Unknowns u = [lambda1..5_0, lambda7_0, x6_0, (t_f,) t_1..t_n], times in TU.
Residuals: [psi, free costates at t_f, S(t_1..t_n), (H_f,) |lambda_0| - 1].
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Callable

import heyoka as hy
import numpy as np
from scipy.optimize import least_squares

from orbit_opt.dynamics.equinoctial import PAR_C, PAR_THROTTLE, PAR_U_MAX
from orbit_opt.equinoctial.cost import Evaluation, TransferEvaluator
from orbit_opt.equinoctial.problem import Problem
from orbit_opt.propagation import equinoctial_integrators, stepping
from orbit_opt.propagation.equinoctial import GuardSettings

_TIME_LIMIT = hy.taylor_outcome.time_limit
_FAIL = 10.0


@dataclass
class StructuredPoint:
    u: np.ndarray
    n_switch: int
    residual_norm: float
    chi: np.ndarray              # [lambda1..5, lambda7, x6_0, t_f s] for TransferEvaluator
    evaluation: Evaluation       # event-based re-propagation of chi
    violation: tuple | None = None    # (arc index, t_s, S) of the worst wrong-sign S
    meta: dict = field(default_factory=dict)

    @property
    def switch_times_s(self) -> np.ndarray:
        return self.meta["switch_times_s"]


class StructuredShooting:
    def __init__(self, problem: Problem, tol: float | None = None, *, free_time: bool = True,
                 tf_s: float | None = None, guards: GuardSettings = GuardSettings()):
        self.problem = problem = problem.with_unit_costate()
        self.free_time = free_time
        self.tol = float(tol or problem.refinement.integration_tolerance)
        self.ev = TransferEvaluator(problem, tol=self.tol, guards=guards)
        self.tu = problem.units.tu_s
        self.tf_fixed_tu = None if tf_s is None else tf_s / self.tu
        if not free_time and tf_s is None:
            raise ValueError("fixed-time structured shooting needs tf_s")
        self._ta = copy.copy(equinoctial_integrators.mee_integrator_scheduled(
            self.tol, guards.mass_floor, guards.p_floor))
        self._ta.pars[PAR_U_MAX] = problem.u_max
        self._ta.pars[PAR_C] = problem.c
        self._diag = equinoctial_integrators.mee_diagnostics()
        self.n_psi = self.ev.n_residuals - 1
        self.max_steps = guards.max_steps

    # ---- layout -------------------------------------------------------------------------------
    def _split(self, u):
        u = np.asarray(u, float)
        if self.free_time:
            return u[:7], float(u[7]), u[8:]
        return u[:7], float(self.tf_fixed_tu), u[7:]

    def pack(self, z, tf_tu, switches_tu) -> np.ndarray:
        head = np.r_[z, tf_tu] if self.free_time else np.asarray(z, float)
        return np.r_[head, switches_tu]

    def chi_of(self, u) -> np.ndarray:
        z, tf, _ = self._split(u)
        return np.r_[z, tf * self.tu]

    # ---- propagation --------------------------------------------------------------------------
    def propagate(self, u):
        """(y_f, [S at each switch]) or None if a guard fired or the times are not ordered."""
        z, tf, sw = self._split(u)
        times = np.r_[0.0, sw, tf]
        if np.any(np.diff(times) <= 0.0) or not np.all(np.isfinite(times)):
            return None
        ta = self._ta
        ta.time = 0.0
        ta.state[:] = self.ev.initial_state(np.r_[z, tf * self.tu])
        ta.reset_cooldowns()
        s_at = []
        for k in range(len(times) - 1):
            ta.pars[PAR_THROTTLE] = 1.0 if k % 2 == 0 else 0.0
            oc = ta.propagate_until(float(times[k + 1]), max_steps=self.max_steps)[0]
            if oc != _TIME_LIMIT or not np.all(np.isfinite(ta.state)):
                return None
            if k < len(times) - 2:
                s_at.append(self.ev.prop.switching(ta.state))
        return np.array(ta.state), np.array(s_at)

    def residuals(self, u) -> np.ndarray:
        z, _, sw = self._split(u)
        n = self.n_psi + len(sw) + (1 if self.free_time else 0) + 1
        out = self.propagate(u)
        if out is None:
            return np.full(n, _FAIL)
        y_f, s_at = out
        x, lam = y_f[:7], y_f[7:]
        ev = self.ev
        r = [x[i] - ev.target_mee[i] for i in range(6) if ev.constrained[i]]
        r += [lam[i] for i in range(6) if not ev.constrained[i]]
        r += list(s_at)
        if self.free_time:
            r.append(float(self.ev.prop.diagnostics(y_f, throttle=1.0)[0]))
        r.append(np.linalg.norm(z[:6]) - 1.0)
        return np.array(r, float)

    # ---- solve and verify ---------------------------------------------------------------------
    def solve(self, u0, max_nfev: int = 400) -> StructuredPoint:
        u0 = np.array(u0, float)
        u0[:6] /= np.linalg.norm(u0[:6])
        r = least_squares(self.residuals, u0, method="lm", diff_step=1e-9, xtol=1e-15,
                          ftol=1e-15, gtol=1e-15, max_nfev=max_nfev)
        u = r.x.copy()
        u[:6] /= np.linalg.norm(u[:6])
        return self.point(u)

    def point(self, u) -> StructuredPoint:
        u = np.asarray(u, float)
        z, tf, sw = self._split(u)
        res = self.residuals(u)
        chi = self.chi_of(u)
        e = self.ev.evaluate(chi)
        p = StructuredPoint(u, len(sw), float(np.linalg.norm(res)), chi, e,
                            meta={"switch_times_s": sw * self.tu})
        if p.residual_norm < 1e-6:
            p.violation = self.worst_violation(u)
        return p

    def worst_violation(self, u, points_per_arc: int = 400, margin: float = 1e-9):
        """(arc index, t_s, S) where S most contradicts its arc's throttle, or None."""
        z, tf, sw = self._split(u)
        times = np.r_[0.0, sw, tf]
        ta = self._ta
        ta.time = 0.0
        ta.state[:] = self.ev.initial_state(np.r_[z, tf * self.tu])
        worst = None
        for k in range(len(times) - 1):
            ta.pars[PAR_THROTTLE] = 1.0 if k % 2 == 0 else 0.0
            a, b = times[k], times[k + 1]
            # dense near the ends too: a tangency at a switch (S' of the wrong sign) is a dip
            # far narrower than the arc
            ends = (b - a) * np.geomspace(1e-7, 0.02, 40)
            grid = np.unique(np.r_[np.linspace(a, b, points_per_arc), a + ends, b - ends])
            out = stepping.propagate_grid(ta, grid, self.max_steps)
            ys = out[-1]
            if ys.shape[0] != len(grid):
                return (k, float("nan"), float("nan"))
            S = self._diag(ys.T.copy(), pars=np.repeat(
                np.array([[0.0], [self.problem.c], [0.0]]), len(grid), axis=1))[1]
            bad = -S if k % 2 == 0 else S      # > 0 means S has the wrong sign for the arc
            for i in (0, len(grid) - 1):       # at an arc's ends S should be 0 or of its sign
                if bad[i] > margin and (worst is None or bad[i] > worst[2]):
                    inside = grid[i] + (1 if i == 0 else -1) * 1e-3 * (grid[-1] - grid[0])
                    worst = (k, float(inside * self.tu), float(bad[i]))
            # A dip narrower than the grid is caught by the parabola through its 3 samples.
            for i in range(1, len(grid) - 1):
                if not (bad[i] >= bad[i - 1] and bad[i] >= bad[i + 1]):
                    continue
                peak, t_peak = _parabola_peak(grid[i - 1:i + 2], bad[i - 1:i + 2])
                if peak > margin and (worst is None or peak > worst[2]):
                    worst = (k, float(t_peak * self.tu), float(peak))
        return worst


def _parabola_peak(t, y):
    """Vertex (value, time) of the parabola through three samples (uneven spacing)."""
    h0, h2 = t[0] - t[1], t[2] - t[1]          # local coordinates about the middle sample
    d0, d2 = y[0] - y[1], y[2] - y[1]
    A = (d2 / h2 - d0 / h0) / (h2 - h0)
    B = d0 / h0 - A * h0
    if A >= 0:
        return y[1], t[1]
    x = float(np.clip(-B / (2 * A), h0, h2))
    return y[1] + B * x + A * x * x, t[1] + x


def structure_from_chi(sh: StructuredShooting, chi) -> np.ndarray | None:
    """u from an event-based transfer: switching times from its arcs, initial and final
    coasts dropped (t_f moved to the end of the last powered arc; an initial coast shifts
    x6_0 and the times)."""
    chi = np.asarray(chi, float)
    e = sh.ev.evaluate(chi)
    arcs = [a for a in e.arcs if a[2] > a[1]]
    if not arcs:
        return None
    shift = 0.0
    z = chi[:7].copy()
    if not arcs[0][0]:
        # initial coast: costates constant, state moves only in x6 -> start later instead
        y = _coast_state(sh, chi, arcs[0][2])
        z[6] = y[5]
        shift = arcs[0][2]
        arcs = arcs[1:]
    if arcs and not arcs[-1][0]:
        arcs = arcs[:-1]
    if not arcs:
        return None
    sw = [a[1] - shift for a in arcs[1:]]
    tf = arcs[-1][2] - shift
    if not sh.free_time:
        tf = sh.tf_fixed_tu * sh.tu
    return sh.pack(z, tf / sh.tu, np.array(sw) / sh.tu)


def _coast_state(sh, chi, t_s):
    ta = sh._ta
    ta.time = 0.0
    ta.state[:] = sh.ev.initial_state(chi)
    ta.pars[PAR_THROTTLE] = 0.0
    ta.propagate_until(t_s / sh.tu)
    return np.array(ta.state)


def insert_arc(sh: StructuredShooting, u, arc: int, t_s: float, half_width_s: float = 30.0):
    """Insert an arc of the opposite type centred at t_s inside arc `arc` (two switches)."""
    z, tf, sw = sh._split(u)
    t = t_s / sh.tu
    h = half_width_s / sh.tu
    times = np.r_[0.0, sw, tf]
    h = min(h, 0.25 * (times[arc + 1] - times[arc]))
    t = float(np.clip(t, times[arc] + 1.5 * h, times[arc + 1] - 1.5 * h))
    new = np.sort(np.r_[sw, t - h, t + h])
    return sh.pack(z, tf, new)


def remove_short_arcs(sh: StructuredShooting, u, min_length_s: float = 1.0):
    """Drop interior arcs shorter than min_length_s (merging their neighbours)."""
    z, tf, sw = sh._split(u)
    times = list(np.r_[0.0, sw, tf])
    changed = True
    while changed and len(times) > 2:
        changed = False
        for k in range(1, len(times) - 2):
            if (times[k + 1] - times[k]) * sh.tu < min_length_s:
                del times[k:k + 2]
                changed = True
                break
    return sh.pack(z, tf, np.array(times[1:-1]))


def continue_structured(make_shooter: Callable[[float], StructuredShooting], u0, params,
                        *, accept: float = 1e-10, on_point: Callable | None = None,
                        max_halvings: int = 8) -> tuple[list, str]:
    """Continue a structured solution over the parameter values `params` (e.g. thrust in N).

    make_shooter(param) builds the shooter for one value. Between accepted values the step is
    halved on failure; after each solve a wrong-sign S inserts an arc, a vanishing arc is
    removed, and the point is re-solved with the new structure.
    """
    out = []
    u = np.asarray(u0, float)
    prev_u = None
    values = list(params)
    cur = values[0]
    sh = make_shooter(cur)
    pt = solve_checked(sh, u, accept)
    if pt is None:
        return out, "start point does not converge"
    out.append((cur, pt))
    (on_point or (lambda v, p: None))(cur, pt)
    u = pt.u
    for target in values[1:]:
        step = target - cur
        halvings = 0
        while abs(target - cur) > 1e-12 * max(1.0, abs(target)):
            nxt = cur + step if abs(step) < abs(target - cur) else target
            sh = make_shooter(nxt)
            guess = u if prev_u is None or len(prev_u) != len(u) else u + (u - prev_u) * 0.5
            pt = solve_checked(sh, guess, accept) or solve_checked(sh, u, accept)
            if pt is None:
                halvings += 1
                if halvings > max_halvings:
                    return out, f"corrector failed between {cur:g} and {nxt:g}"
                step /= 2.0
                continue
            prev_u, u, cur = (u if len(u) == len(pt.u) else None), pt.u, nxt
            out.append((cur, pt))
            (on_point or (lambda v, p: None))(cur, pt)
    return out, "reached the end"


def solve_checked(sh, u, accept, max_repairs: int = 4):
    """Solve, then repair the structure until S has the right sign everywhere."""
    for _ in range(max_repairs + 1):
        u = remove_short_arcs(sh, u)
        pt = sh.solve(u)
        if pt.residual_norm > accept:
            return None
        if pt.violation is None:
            return pt
        arc, t_s, _ = pt.violation
        if not np.isfinite(t_s):
            return None
        u = insert_arc(sh, pt.u, arc, t_s)
    return None


def _h_end(sh, u) -> float:
    out = sh.propagate(u)
    return float("nan") if out is None else float(sh.ev.prop.diagnostics(out[0], 1.0)[0])


def trace_tf_arclength(problem: Problem, chi0, *, direction: float = 1.0, ds: float = 0.05,
                       max_ds: float = 0.3, min_ds: float = 1e-5, max_points: int = 500,
                       tol: float = 1e-12, accept: float = 1e-10, tf_scale_s: float = 1000.0,
                       on_point: Callable | None = None, u0=None) -> tuple[list, str]:
    """Pseudo-arclength continuation in t_f of fixed-time structured extremals.

    Passes folds (t_f turning points) and arc births (a wrong-sign S inserts an arc, after
    which the tangent restarts). The start structure comes from an event-based propagation
    of chi0 unless u0 (fixed-time layout at chi0's t_f) gives it. Returns (list of
    (t_f s, StructuredPoint), stop reason).
    """
    lo, hi = problem.lower[7], problem.upper[7]
    chi0 = np.asarray(chi0, float)
    sh = StructuredShooting(problem, tol, free_time=False, tf_s=float(chi0[7]))
    on = on_point or (lambda tf, p: None)

    def at(tf_s, u):
        sh.tf_fixed_tu = tf_s / sh.tu
        return solve_checked(sh, u, accept)

    def F(v):
        tf_s = v[-1] * tf_scale_s
        if not lo <= tf_s <= hi:
            return None
        sh.tf_fixed_tu = tf_s / sh.tu
        return sh.residuals(v[:-1])

    if u0 is None:
        u0 = structure_from_chi(sh, chi0)
    if u0 is None:
        return [], "no powered arc in the start point"
    out = []

    def restart(tf_s, u):
        a = at(tf_s, u)
        if a is None:
            return None
        b = at(tf_s + np.sign(direction) * 20.0, a.u)
        if b is None or len(b.u) != len(a.u):
            return None
        out.extend([(tf_s, a), (tf_s + np.sign(direction) * 20.0, b)])
        on(tf_s, a)
        on(out[-1][0], b)
        return [np.r_[a.u, tf_s / tf_scale_s], np.r_[b.u, out[-1][0] / tf_scale_s]]

    hist = restart(float(chi0[7]), u0)
    if hist is None:
        return out, "start point does not converge"
    while len(out) < max_points:
        v0, v1 = hist[-2], hist[-1]
        t = v1 - v0
        t /= np.linalg.norm(t)
        pred = v1 + ds * t

        def G(v):
            r = F(v)
            if r is None:
                return np.full(len(v), _FAIL)
            return np.r_[r, (v - pred) @ t]

        r = least_squares(G, pred, method="lm", diff_step=1e-9, xtol=1e-15, ftol=1e-15,
                          gtol=1e-15, max_nfev=200)
        v = r.x
        tf_s = v[-1] * tf_scale_s
        ok = np.linalg.norm(r.fun) <= accept and np.linalg.norm(v - v1) <= 3 * ds
        if not ok:
            ds /= 2.0
            if ds < min_ds:
                return out, f"corrector failed below ds {min_ds} at t_f {v1[-1] * tf_scale_s:.1f} s"
            continue
        sh.tf_fixed_tu = tf_s / sh.tu
        pt = sh.point(v[:-1])
        short = len(remove_short_arcs(sh, pt.u)) != len(pt.u)
        if pt.violation is not None and pt.violation[0] == pt.n_switch and \
                abs(_h_end(sh, pt.u)) < 1e-4:
            # S(t_f) = -H/u_max: the last burn ends where H reaches 0, and beyond it a final
            # coast (the free-time degeneracy) would be born; the free-time extremal is here
            return out, f"H -> 0 at t_f {v1[-1] * tf_scale_s:.1f} s (free-time end)"
        if pt.violation is not None or short:
            # the structure changes here: repair at this t_f and restart the tangent
            direction = np.sign(v[-1] - v1[-1]) or direction
            new = restart(tf_s, pt.u)
            if new is None and pt.violation is not None:
                # A birth can be a fold: the branch with the new arc exists only on the near
                # side, where it meets the old one. Insert the arc at the last accepted t_f
                # and go back.
                tf_prev = v1[-1] * tf_scale_s
                sh.tf_fixed_tu = tf_prev / sh.tu
                arc, t_arc, _ = pt.violation
                u_new = insert_arc(sh, v1[:-1], arc, t_arc, half_width_s=5.0)
                direction = -direction
                new = restart(tf_prev + direction * 40.0, u_new)
                if new is None:
                    direction = -direction
            for ahead in (30.0, 80.0):
                if new is not None:
                    break
                # an arc dies (maybe while another is born): the branch without the short
                # arc starts a little further on; solve_checked inserts the new one
                tf_next = tf_s + direction * ahead
                sh.tf_fixed_tu = tf_next / sh.tu
                new = restart(tf_next, remove_short_arcs(sh, pt.u, min_length_s=30.0))
            if new is None:
                return out, f"structure repair failed at t_f {tf_s:.1f} s"
            hist = new
            ds = 0.05
            continue
        out.append((tf_s, pt))
        on(tf_s, pt)
        hist.append(v)
        if tf_s <= lo + 1e-6 or tf_s >= hi - 1e-6:
            return out, "reached a t_f bound"
        ds = min(max_ds, ds * 1.3)
    return out, "max points"
