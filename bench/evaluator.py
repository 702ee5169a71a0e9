"""Evaluations per second per core (one process) of the J_mod evaluation, heyoka vs scipy.

  python bench/evaluator.py [--n 1000] [--scipy-n 40]

Individuals: random in the global-window bounds (paper000-global), and near-optimal ones
(a stored solution perturbed by 1e-4 of each bound width). Tolerances: the DE default and the
refinement default. scipy: solve_ivp(DOP853) on the same right-hand side (compiled cfunc
called from Python) with the same switching events, for a ratio on identical work.
Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.integrate import solve_ivp

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue, solutions
from orbit_opt.propagation import equinoctial_integrators as jit
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.dynamics.equinoctial import PAR_THROTTLE


def near_optimal(problem, n, rng):
    recs = [r for r in solutions.load_all() if r["problem"] == problem.name]
    if not recs:
        return None
    base = equinoctial_store.chi_of(recs[0])
    width = np.array(problem.upper) - np.array(problem.lower)
    return np.clip(base + 1e-4 * width * rng.standard_normal((n, 8)), problem.lower, problem.upper)


def rate(ev, rows):
    ev.batch(rows[:5])   # warm-up
    t = time.perf_counter()
    ev.batch(rows)
    return len(rows) / (time.perf_counter() - t)


def scipy_evaluate(ev, chi, tol):
    """Same bang-bang propagation as MEEPropagator, with solve_ivp(DOP853)."""
    rhs = jit.mee_rhs_cfunc()
    diag = jit.mee_diagnostics()
    pars = np.array([ev.problem.u_max, ev.problem.c, 0.0])
    y = ev.initial_state(chi)
    tf = ev.tf_canonical(chi)
    pars[PAR_THROTTLE] = 1.0 if ev.prop.switching(y) > 0 else 0.0
    t = 0.0

    def f(_t, yy):
        return rhs(yy, pars=pars)

    def s_event(_t, yy):
        return diag(yy, pars=pars)[1]
    s_event.terminal = True

    def mass(_t, yy):
        return yy[6] - ev.prop.guards.mass_floor
    mass.terminal = True

    for _ in range(2 * ev.prop.guards.max_switches):
        sol = solve_ivp(f, (t, tf), y, method="DOP853", rtol=tol, atol=tol, events=[s_event, mass])
        y, t = sol.y[:, -1], sol.t[-1]
        if sol.status != 1 or len(sol.t_events[1]):
            break
        pars[PAR_THROTTLE] = 1.0 - pars[PAR_THROTTLE]
        t = np.nextafter(t, tf)   # step past the root so the event does not re-trigger
    return y


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--scipy-n", type=int, default=30)
    args = ap.parse_args()
    p = catalogue.builtin("paper000-global")
    rng = np.random.default_rng(0)
    random_rows = rng.uniform(p.lower, p.upper, size=(args.n, 8))
    near_rows = near_optimal(p, args.n, rng)
    out = {"problem": p.name, "n": args.n}
    for label, tol in (("de", p.de.integration_tolerance),
                       ("refine", p.refinement.integration_tolerance)):
        ev = TransferEvaluator(p, tol=tol)
        out[f"random_{label}_tol"] = tol
        out[f"random_{label}_evals_per_s"] = rate(ev, random_rows)
        if near_rows is not None:
            out[f"near_optimal_{label}_evals_per_s"] = rate(ev, near_rows)
        # scipy on the same individuals (fewer: it is slow)
        sub = random_rows[: args.scipy_n]
        ev.batch(sub)
        t = time.perf_counter()
        ev.batch(sub)
        t_hy = time.perf_counter() - t
        t = time.perf_counter()
        for chi in sub:
            scipy_evaluate(ev, chi, tol)
        t_sp = time.perf_counter() - t
        out[f"scipy_dop853_{label}_evals_per_s"] = len(sub) / t_sp
        out[f"heyoka_over_scipy_{label}"] = t_sp / t_hy
        print(f"tol {tol:.0e}: random {out[f'random_{label}_evals_per_s']:.0f}/s"
              + (f", near-optimal {out[f'near_optimal_{label}_evals_per_s']:.0f}/s"
                 if near_rows is not None else "")
              + f"; scipy DOP853 {out[f'scipy_dop853_{label}_evals_per_s']:.1f}/s "
                f"(heyoka x{out[f'heyoka_over_scipy_{label}']:.0f})", flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
