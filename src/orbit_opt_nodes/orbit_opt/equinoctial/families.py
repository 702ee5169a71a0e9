"""Fixed-time shooting and continuation (in t_f and in thrust) of paper 000 extremals.

With t_f fixed the TPBVP is smooth: unknowns z = [lambda1..5_0, lambda7_0, x6_0], residuals
[psi, free-element costates at t_f, |lambda_0| - 1], 7 x 7, and Levenberg-Marquardt reaches
~1e-13. The free-time condition H_f = 0 is then a scalar root of H(t_f) along the family,
which avoids the kink of the H_f row at S(0) = 0 that floors free-time shooting near 1e-8.

H is constant along an extremal and dx7f/dt_f = H / (lambda7_f TU) (envelope), so walking t_f down a
family from a free-time extremal shows what shorter transfers cost, and every sign change of
H on the way is another free-time extremal.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from orbit_opt.equinoctial.cost import Evaluation, TransferEvaluator
from orbit_opt.equinoctial.problem import Problem
from orbit_opt.propagation.status import Status

_FAIL = 10.0


@dataclass
class FamilyPoint:
    tf_s: float
    z: np.ndarray                # [lambda1..5_0, lambda7_0, x6_0]
    residual_norm: float         # fixed-time residuals
    evaluation: Evaluation

    @property
    def chi(self) -> np.ndarray:
        return np.r_[self.z, self.tf_s]

    @property
    def h(self) -> float:
        return float(self.evaluation.h_f)


@dataclass
class Family:
    points: list = field(default_factory=list)
    free_time: list = field(default_factory=list)   # FamilyPoints with H_f = 0
    stop_reason: str = ""


class FixedTimeShooting:
    def __init__(self, problem: Problem, tol: float | None = None):
        self.problem = problem = problem.with_unit_costate()
        self.ev = TransferEvaluator(problem, tol=tol or problem.refinement.integration_tolerance)
        self.n_psi = self.ev.n_residuals - 1     # psi + free costates, without the H row

    def residuals(self, z, tf_s: float) -> np.ndarray:
        e = self.ev.evaluate(np.r_[z, tf_s])
        if e.status not in (Status.OK, Status.LAMBDA7F_NONNEGATIVE):
            return np.full(self.n_psi + 1, _FAIL)
        return np.r_[e.residuals[:self.n_psi], np.linalg.norm(z[:6]) - 1.0]

    def solve_first(self, guesses, tf_s: float, accept: float) -> FamilyPoint:
        """Solve from each guess in turn until one converges; the last attempt otherwise."""
        for z0 in guesses:
            pt = self.solve(z0, tf_s)
            if pt.residual_norm <= accept:
                break
        return pt

    def solve(self, z0, tf_s: float, max_nfev: int = 400) -> FamilyPoint:
        z0 = np.array(z0, float)
        z0[:6] /= np.linalg.norm(z0[:6])
        r = least_squares(self.residuals, z0, args=(tf_s,), method="lm", diff_step=1e-8,
                          xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=max_nfev)
        z = r.x.copy()
        z[:6] /= np.linalg.norm(z[:6])
        z[6] = (z[6] + np.pi) % (2 * np.pi) - np.pi
        e = self.ev.evaluate(np.r_[z, tf_s])
        return FamilyPoint(tf_s, z, float(np.linalg.norm(self.residuals(z, tf_s))), e)


def trace_tf(shooter: FixedTimeShooting, chi0, tf_end_s: float, step_s: float = 250.0, *,
             accept: float = 1e-9, min_step_s: float = 5.0, h_tol: float = 1e-12,
             on_point: Callable | None = None) -> Family:
    """Walk the fixed-time family from chi0 to t_f = tf_end_s (either direction).

    Secant predictor, step halving on a failed corrector; each sign change of H between two
    accepted points is bisected (secant on H(t_f)) to a free-time extremal.
    """
    chi0 = np.asarray(chi0, float)
    direction = np.sign(tf_end_s - chi0[7]) or 1.0
    fam = Family()
    pt = shooter.solve(chi0[:7], chi0[7])
    if pt.residual_norm > accept:
        fam.stop_reason = f"start point does not converge ({pt.residual_norm:.1e})"
        return fam
    fam.points.append(pt)
    (on_point or (lambda p: None))(pt)
    step = abs(step_s)
    prev = None
    while (tf_end_s - pt.tf_s) * direction > 1e-9:
        tf = pt.tf_s + direction * min(step, abs(tf_end_s - pt.tf_s))
        guess = pt.z if prev is None else _secant(prev, pt, tf)
        new = shooter.solve_first((guess, pt.z), tf, accept)
        if new.residual_norm > accept:
            step /= 2.0
            if step >= min_step_s:
                continue
            # A switch appearing tangentially makes the map sqrt-like at the fold; the
            # corrector stalls there but converges once past it, so jump over.
            new = _jump(shooter, pt, direction, abs(step_s), tf_end_s, accept)
            if new is None:
                fam.stop_reason = f"corrector failed below {min_step_s} s steps at t_f {tf:.1f} s"
                return fam
            prev = None
        if abs(pt.h) > h_tol and abs(new.h) > h_tol and np.sign(new.h) != np.sign(pt.h):
            root = _h_root(shooter, pt, new, accept, h_tol)
            if root is not None:
                fam.free_time.append(root)
        prev, pt = pt, new
        fam.points.append(pt)
        (on_point or (lambda p: None))(pt)
        step = min(abs(step_s), step * 1.5)
    fam.stop_reason = "reached t_f end"
    return fam


def _jump(shooter, pt: FamilyPoint, direction: float, step_s: float, tf_end_s: float,
          accept: float) -> FamilyPoint | None:
    for k in (0.5, 1.0, 2.0, 4.0):
        tf = pt.tf_s + direction * k * step_s
        if (tf_end_s - tf) * direction < 0:
            tf = tf_end_s
        new = shooter.solve(pt.z, tf, max_nfev=800)
        if new.residual_norm <= accept:
            return new
    return None


def _h_root(shooter, a: FamilyPoint, b: FamilyPoint, accept: float, h_tol: float,
            max_iter: int = 40) -> FamilyPoint | None:
    """Illinois-safeguarded secant on H(t_f) between two family points of opposite H."""
    best = None
    for _ in range(max_iter):
        t = b.tf_s - b.h * (b.tf_s - a.tf_s) / (b.h - a.h)
        lo, hi = sorted((a.tf_s, b.tf_s))
        if not lo < t < hi:
            t = 0.5 * (a.tf_s + b.tf_s)
        w = (t - a.tf_s) / (b.tf_s - a.tf_s)
        c = shooter.solve_first((a.z + w * (b.z - a.z), a.z if w < 0.5 else b.z), t, accept)
        if c.residual_norm > accept:
            return best
        if best is None or abs(c.h) < abs(best.h):
            best = c
        if abs(c.h) <= h_tol or hi - lo < 1e-9:
            return best
        if np.sign(c.h) == np.sign(b.h):
            b = c
            a = FamilyPoint(a.tf_s, a.z, a.residual_norm, _halve_h(a.evaluation))
        else:
            a, b = b, c
    return best


def _secant(a: FamilyPoint, b: FamilyPoint, tf_s: float) -> np.ndarray:
    """z at tf_s on the line through two family points (the predictor)."""
    return b.z + (b.z - a.z) * (tf_s - b.tf_s) / (b.tf_s - a.tf_s)


def _halve_h(e: Evaluation) -> Evaluation:
    """Illinois step: the retained end's H counts half, so regula falsi cannot stall."""
    return dataclasses.replace(e, h_f=0.5 * e.h_f)


def free_time_extremal(shooter: FixedTimeShooting, chi0, *, probe_s: float = 20.0,
                       max_step_s: float = 500.0, accept: float = 1e-9, h_tol: float = 1e-12,
                       max_iter: int = 60, start: FamilyPoint | None = None) -> FamilyPoint | None:
    """From chi0 (any t_f), walk its fixed-time family to a zero of H by secant steps.

    start: chi0 already solved at its t_f (saves solving it again).
    Returns None if the family cannot be followed or H has no zero within the t_f bounds.
    """
    lo, hi = shooter.problem.lower[7], shooter.problem.upper[7]
    a = start or shooter.solve(np.asarray(chi0, float)[:7], float(chi0[7]))
    if a.residual_norm > accept:
        return None
    if abs(a.h) <= h_tol:
        return a
    tb = a.tf_s + probe_s if a.tf_s + probe_s <= hi else a.tf_s - probe_s
    b = shooter.solve(a.z, tb)
    if b.residual_norm > accept:
        return None
    for _ in range(max_iter):
        if np.sign(a.h) != np.sign(b.h):
            return _h_root(shooter, a, b, accept, h_tol)
        if abs(b.h) <= h_tol:
            return b
        slope = (b.h - a.h) / (b.tf_s - a.tf_s)
        if slope == 0:
            return None
        t = b.tf_s - b.h / slope
        t = b.tf_s + np.clip(t - b.tf_s, -max_step_s, max_step_s)
        t = float(np.clip(t, lo, hi))
        if t == b.tf_s:
            return None
        c = shooter.solve_first((_secant(a, b, t), b.z), t, accept)
        step = t - b.tf_s
        while c.residual_norm > accept and abs(step) > 5.0:
            step /= 2.0
            c = shooter.solve(b.z, b.tf_s + step)
        if c.residual_norm > accept:
            return None
        a, b = b, c
    return None


def with_thrust(problem: Problem, thrust_n: float) -> Problem:
    return problem.with_overrides([f"spacecraft.max_thrust_n={float(thrust_n)!r}"])


def continue_thrust(problem: Problem, chi0, thrust_end_n: float, *, ratio: float = 0.97,
                    tol: float | None = None, accept: float = 1e-9, min_ratio: float = 0.999,
                    on_point: Callable | None = None) -> tuple[list, str]:
    """Fixed-time family in thrust: from chi0 at problem's thrust to thrust_end_n.

    Geometric steps (thrust *= ratio), halved in log on a failed corrector. Returns the list
    of (thrust_n, FamilyPoint) and a stop reason.
    """
    chi0 = np.asarray(chi0, float)
    tf = float(chi0[7])
    t_now = problem.spacecraft.max_thrust_n
    sh = FixedTimeShooting(problem, tol)
    pt = sh.solve(chi0[:7], tf)
    if pt.residual_norm > accept:
        return [], f"start point does not converge ({pt.residual_norm:.1e})"
    out = [(t_now, pt)]
    (on_point or (lambda t, p: None))(t_now, pt)
    log_step = abs(np.log(ratio))
    sign = np.sign(np.log(thrust_end_n / t_now))
    prev = None
    while abs(np.log(thrust_end_n / t_now)) > 1e-12:
        t_new = t_now * np.exp(sign * min(log_step, abs(np.log(thrust_end_n / t_now))))
        sh = FixedTimeShooting(with_thrust(problem, t_new), tol)
        guess = pt.z if prev is None else 2 * pt.z - prev.z
        new = sh.solve_first((guess, pt.z), tf, accept)
        if new.residual_norm > accept:
            log_step /= 2.0
            if log_step < abs(np.log(min_ratio)):
                return out, f"corrector failed at {t_new:.3f} N"
            prev = None
            continue
        prev, pt, t_now = pt, new, t_new
        out.append((t_now, pt))
        (on_point or (lambda t, p: None))(t_now, pt)
        log_step = min(abs(np.log(ratio)), log_step * 1.5)
    return out, "reached thrust end"

