"""Row and job kinds of paper 000's equinoctial problems (the contract: orbit_opt.kinds).

  j_mod             chi -> J_mod (eq. 31 or its variant), the IHM's DE cost
  mintime_residual  min-time unknowns z -> |shooting residual| (the multistart's score)
  mintime_solve     z -> the Levenberg-Marquardt min-time solution (MINTIME_SOLVE_OUT)
  polish            chi -> the refined extremal (refine.Refiner)
  min_fuel_family   a min-time extremal -> the min-fuel family that leaves it, traced up in
                    t_f until H -> 0, and the free-time extremal there (min_time.py)
"""
from __future__ import annotations

import numpy as np

from orbit_opt.equinoctial import min_time as mintime
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.equinoctial.min_time import MinTimeShooting
from orbit_opt.equinoctial.problem import MEE, PARAMETER_NAMES, Problem
from orbit_opt.equinoctial.refine import Refiner
from orbit_opt.kinds import JobKind, JobResult, ProblemCache, RowKind, RowResult

FAMILY_OUT = ["points", "free_time", "tf_s", "x7f", "J_mod", "best_window_tf_s",
              "best_window_x7f", "best_window_H"]

def family_window(problem: Problem, t_min_s: float) -> Problem:
    """The family starts just above the min-time t_f, usually below the problem's window."""
    lo = min(problem.lower[7], 0.9 * t_min_s)
    return problem.with_overrides([f"bounds.tf_s=[{lo!r}, {problem.upper[7]!r}]"])

def family_job(problem: Problem, z, on_progress) -> JobResult:
    """Trace the min-fuel family from the min-time extremal z and solve its free-time end."""
    sh = mintime.MinTimeShooting(problem)
    pt = sh.point(np.asarray(z, float))
    fam_problem = family_window(problem, pt.tf_s)
    lo, hi = problem.lower[7], problem.upper[7]
    best = {"x7f": -np.inf}
    n = [0]

    def on(tf, q):
        e = q.evaluation
        n[0] += 1
        # e is the event-based re-propagation of the structured point; where it does not
        # reproduce it (a guard, a grazing switch missed: x7f 0.97 on a 1000 N family) its x7f
        # and H say nothing about the family point. A reproduced fixed-time extremal meets
        # psi = 0 and the transversality (all residuals but the H term) to ~1e-10.
        ok = int(e.status) == 0 and bool(np.all(np.abs(e.residuals[:-1]) < 1e-6))
        on_progress("family", n[0], {"tf_s": tf, "x7f": e.x7f, "H": e.h_f,
                                     "switches": float(q.n_switch),
                                     "residual_norm": q.residual_norm, "event_ok": float(ok)})
        if ok and lo <= tf <= hi and np.isfinite(e.x7f) and e.x7f > best["x7f"]:
            best.update(x7f=e.x7f, tf_s=tf, H=e.h_f, chi=q.chi.copy())

    pts, why = mintime.min_fuel_family(fam_problem, pt, on_point=on,
                                       max_points=problem.continuation.max_family_points)
    values = {"points": float(len(pts)), "free_time": 0.0, "start_tf_s": pt.tf_s,
              "point_budget": float(why == "max points")}
    if "chi" in best:
        values.update(best_window_tf_s=best["tf_s"], best_window_x7f=best["x7f"],
                      best_window_H=best["H"])
    note = f"family: {len(pts)} points, {why}"
    if pts and why.startswith("H -> 0"):
        tf_end, q_end = pts[-1]
        ft = mintime.free_time_from(problem, tf_end, q_end.u)
        chi = ft.chi.copy()
        chi[6] = (chi[6] + np.pi) % (2 * np.pi) - np.pi
        e = TransferEvaluator(problem, tol=problem.refinement.integration_tolerance).evaluate(chi)
        ok = (ft.violation is None and e.j_mod <= problem.refinement.accept_j_mod
              and lo <= e.tf_s <= hi)
        on_progress("free_time", 1, {"tf_s": e.tf_s, "x7f": e.x7f, "J_mod": e.j_mod,
                                     "powered_arcs": float(e.powered_arcs),
                                     "verified": float(ok)})
        values.update(free_time=float(ok), tf_s=e.tf_s, x7f=e.x7f, J_mod=e.j_mod)
        note += (f"; free-time extremal x7f {e.x7f:.5f} at t_f {e.tf_s:.1f} s, J_mod "
                 f"{e.j_mod:.1e}" + ("" if ok else " (rejected: outside the window, wrong-sign "
                                     "S or J_mod above refinement.accept_j_mod)"))
        if ok:
            return JobResult(chi, e, values, note)
    if "chi" in best:
        e = TransferEvaluator(problem, tol=problem.refinement.integration_tolerance).evaluate(best["chi"])
        return JobResult(best["chi"], e, values, note)
    return JobResult(None, None, values, note)


MINTIME_SOLVE_OUT = ["z1", "z2", "z3", "z4", "z5", "x6_0_rad", "tf_tu", "residual_norm",
                     "lambda0", "tf_s", "x7f"]

_EVALUATORS = ProblemCache(TransferEvaluator)

_MINTIME = ProblemCache(lambda p: MinTimeShooting(p))

_REFINERS = ProblemCache(Refiner, size=2)

def final_evaluator(problem) -> TransferEvaluator:
    """The evaluator at the refinement tolerance of this problem (cached with its refiner)."""
    return _REFINERS.get(problem).ev

def _j_mod(problem, rows):
    J, R, St = _EVALUATORS.get(problem).batch(rows)
    return RowResult(J[:, None], np.asarray(St, int), R)

def _mintime_residual(problem, rows):
    sh = _MINTIME.get(problem)
    return RowResult(np.array([[float(np.linalg.norm(sh.residuals(z)))] for z in rows]),
                     np.zeros(len(rows), int))

def _mintime_solve(problem, rows):
    sh = _MINTIME.get(problem)
    out = []
    for z in rows:
        p = sh.solve(z)
        out.append(np.r_[p.z, p.residual_norm, p.lambda0, p.tf_s, p.x7f])
    return RowResult(np.array(out).reshape(len(rows), len(MINTIME_SOLVE_OUT)),
                     np.zeros(len(rows), int))

def _polish(problem, params, on_progress):
    r = _REFINERS.get(problem).refine(params)
    return JobResult(r.chi, r.evaluation, {"stages": float(len(r.stages))})

ROW_KINDS = {
    "j_mod": RowKind(MEE, len(PARAMETER_NAMES), _j_mod),
    "mintime_residual": RowKind(MEE, 7, _mintime_residual),
    "mintime_solve": RowKind(MEE, 7, _mintime_solve),
}
JOB_KINDS = {
    "polish": JobKind(MEE, len(PARAMETER_NAMES), _polish),
    "min_fuel_family": JobKind(MEE, 7, family_job),
}
