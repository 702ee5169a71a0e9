"""method=continuation: min-time transfer first, then the min-fuel family that leaves it.

1. Multistart for the free-departure minimum-time transfer (thrust always on): seeded random
   unit costates, departure longitudes and t_f (30-99 % of the full-burn time) are scored by
   their shooting residual on the evaluators (row kind mintime_residual); the best are solved
   by Levenberg-Marquardt, also on the evaluators (mintime_solve); the distinct normal
   extremals are kept, shortest first.
2. From each of the `continuation.starts` shortest, one job per evaluator (min_fuel_family):
   the fixed-time min-fuel family that opens a coast where S touches 0, traced up in t_f by
   structured pseudo-arclength through folds and arc births and deaths until H -> 0, then the
   free-time structured solve there, re-checked by the event-based evaluator at tol 1e-13.
3. The best verified free-time extremal inside the problem's t_f window is the result. With
   none, the best fixed-time family point inside the window of each family that stopped
   before H -> 0 (at a change of its switching structure; not at its point budget) is
   polished (job kind polish, the DE route's refiner, t_f free): on a user's Earth-orbit
   transfers that reaches a verified free-time extremal in a few seconds
   (bench/paper000_user.py). Still none: the best family point is returned as
   not_converged, with the reason.

Every random number is drawn here (one seed), every row and job depends on its input alone,
so the result does not depend on how many evaluators share the work.
"""
from __future__ import annotations

import math

import numpy as np

from orbit_opt.equinoctial import min_time as mintime
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.equinoctial.problem import Problem
from orbit_opt.equinoctial.trajectory import sample
from orbit_opt.equinoctial.work import MINTIME_SOLVE_OUT
from orbit_opt.strategies.base import Cancelled, Outcome, Pipeline

# The multistart samples whole transfers at random: fine for a few to a few tens of
# revolutions (1000 N: ~2, 100 N: ~22); at 10 N (~220) each LM solve is minutes long and the
# random starts do not converge (measured: bench/mintime.py needs target continuation there).
MAX_MULTISTART_REVOLUTIONS = 60

def revolutions_in_window(problem: Problem) -> float:
    """Revolutions of the initial orbit in the multistart's longest t_f.

    Parameters
    ----------
    problem : Problem
        Paper 000's problem.

    Returns
    -------
    float
        Longest multistart t_f [s] / the initial orbit's period [s].
    """
    a = problem.initial_orbit.a_km
    period_s = 2.0 * math.pi * math.sqrt(a ** 3 / problem.mu_km3_s2)
    return mintime.min_time_window_s(problem)[1] / period_s

class _Point:
    def __init__(self, row):
        d = dict(zip(MINTIME_SOLVE_OUT, row))
        self.z = np.asarray(row[:7], float)
        self.residual_norm, self.lambda0 = d["residual_norm"], d["lambda0"]
        self.tf_s, self.x6_0, self.x7f = d["tf_s"], d["x6_0_rad"], d["x7f"]

class ContinuationStrategy:
    """method=continuation: min-time multistart, min-fuel family per start, free-time solve.

    Parameters
    ----------
    problem : Problem
        Paper 000's problem (its continuation settings).
    """
    name = "continuation"

    def __init__(self, problem: Problem):
        self.problem = problem

    def run(self, pipe: Pipeline) -> Outcome:
        """The module's three steps on the pipeline; the best family result is re-evaluated here.

        Parameters
        ----------
        pipe : Pipeline
            The pipeline (rows mintime_residual and mintime_solve, jobs min_fuel_family).

        Returns
        -------
        Outcome
            "converged" with a verified free-time extremal, else "not_converged" with the best
            family point inside the window (or none) and the reason in note.

        Raises
        ------
        Cancelled
            When the pipeline's cancel flag is set.
        """
        p, c = self.problem, self.problem.continuation
        revs = revolutions_in_window(p)
        if revs > MAX_MULTISTART_REVOLUTIONS:
            return Outcome("not_converged", self.name,
                           note=f"a min-time transfer here takes up to ~{revs:.0f} revolutions "
                                f"(full-burn time / initial period); the multistart from no "
                                f"guess is for at most {MAX_MULTISTART_REVOLUTIONS}: continuation "
                                "on the target orbit reaches it (bench/mintime.py --parts 10n)")
        sh = mintime.MinTimeShooting(p)
        rows = mintime.multistart_samples(sh, mintime.min_time_window_s(p), c.multistart_samples,
                                          c.seed)
        pipe.state("running")
        norms = pipe.evaluate("mintime_residual", rows)[:, 0]
        evaluations = len(rows)
        order = np.argsort(norms, kind="stable")[:c.multistart_solves]
        pipe.progress("multistart", 1, {"samples": float(len(rows)),
                                        "best_residual": float(norms[order[0]])})
        if pipe.cancelled():
            raise Cancelled()
        solved = pipe.evaluate("mintime_solve", rows[order], generation=1)
        evaluations += len(order)
        starts = mintime.distinct_normal([_Point(r) for r in solved])
        for k, q in enumerate(starts):
            pipe.progress("min_time", k + 1, {"tf_s": q.tf_s, "x7f": q.x7f, "x6_0_rad": q.x6_0,
                                              "lambda0": q.lambda0,
                                              "residual_norm": q.residual_norm})
        pipe.log(f"multistart: {len(starts)} min-time extremals"
                 + (f", shortest {starts[0].tf_s:.1f} s" if starts else ""))
        if not starts:
            return Outcome("not_converged", self.name, evaluations=evaluations,
                           note=f"no minimum-time transfer found by the multistart "
                                f"({c.multistart_samples} samples, {c.multistart_solves} solves, "
                                f"seed {c.seed}); many-revolution transfers need continuation "
                                "on the target orbit (bench/mintime.py --parts 10n)")
        if pipe.cancelled():
            raise Cancelled()
        pipe.state("refining")
        results = pipe.jobs("min_fuel_family", [q.z for q in starts[:c.starts]])
        pipe.state("running")
        notes = [f"start {k} (min-time t_f {q.tf_s:.1f} s): {r.note}"
                 for k, (q, r) in enumerate(zip(starts, results))]
        verified = [r for r in results if r.values.get("free_time") == 1.0]
        pool = verified or [r for r in results if r.chi is not None]
        if not pool:
            return Outcome("not_converged", self.name, evaluations=evaluations,
                           note="; ".join(notes))
        ev = TransferEvaluator(p, tol=p.refinement.integration_tolerance)
        # a family that used up continuation.max_family_points stopped by the user's budget,
        # not at a structure change: its point is not polished (the budget also bounds that)
        stopped = [r for r in pool if r.values.get("point_budget") != 1.0]
        if not verified and stopped:
            polished = self._polished(pipe, ev, stopped)
            if polished:
                best, e = max(polished, key=lambda q: q[1].x7f)
                return Outcome("converged", self.name, best, e, sample(ev, best),
                               evaluations=evaluations, residual_names=ev.residual_names,
                               note=f"the families stopped before H = 0; the best family point "
                                    f"polished to a free-time extremal (J_mod {e.j_mod:.1e}). "
                                    + "; ".join(notes))
        best = max(pool, key=lambda r: r.evaluation.x7f)   # max: first of equals, by start
        # re-evaluated here: the result never rests on an evaluator's word alone
        e = ev.evaluate(best.chi)
        if verified and not e.j_mod <= p.refinement.accept_j_mod:
            return Outcome("not_converged", self.name, best.chi, e, sample(ev, best.chi),
                           evaluations=evaluations, residual_names=ev.residual_names,
                           note=f"the evaluator's extremal did not re-verify here (J_mod "
                                f"{e.j_mod:.2e})")
        status = "converged" if verified else "not_converged"
        note = "; ".join(notes)
        if not verified:
            note = ("no free-time extremal (H = 0) inside the t_f window on the families"
                    + ("" if not stopped else ", nor by polishing their best points")
                    + "; best family point in the window returned (H != 0). " + note)
        return Outcome(status, self.name, best.chi, e, sample(ev, best.chi),
                       evaluations=evaluations, note=note, residual_names=ev.residual_names)

    def _polished(self, pipe, ev, pool) -> list:
        """(chi, Evaluation) of the family points polished (polish jobs) into verified
        free-time extremals inside the t_f window, re-evaluated here."""
        p = self.problem
        pipe.state("refining")
        try:
            jobs = pipe.jobs("polish", [np.asarray(r.chi, float) for r in pool])
        finally:
            pipe.state("running")
        if pipe.cancelled():
            raise Cancelled()
        out = []
        for r in jobs:
            if r is None or r.chi is None:
                continue
            chi = np.asarray(r.chi, float)
            e = ev.evaluate(chi)
            if e.j_mod <= p.refinement.accept_j_mod and p.lower[7] <= e.tf_s <= p.upper[7]:
                out.append((chi, e))
        return out
