"""From the energy-optimal solution to the smoothed fuel-optimal family (paper 001 eq. 30),
shared by every shooter (two-body leg, two-body chain, CR3BP leg).

- `fuel_starts`: the fuel start k [lambda_r, lambda_v]_energy with lambda_m0 from a few
  values and k around k0 = (1 - lambda_m0) / (c T_max) (internal units, m0 = 1): on a thrust
  arc of the energy solution |lambda_v| = |a_c| ~ T_max / m, and the fuel switching function
  rho = 0 needs |lambda_v| = (1 - lambda_m) m / c (docs/model-facts.md#fuel-start-generality: the
  energy costates as they are fit only some spacecraft). Ranked by the residual at the first
  smoothing parameter.
- `first_converged`: Newton on the best few ranked starts.
- `doubling`: the schedule p0 2^k up to p_max.
- `continue_smoothing`: walk p through a schedule, each step warm-started from the last
  converged one; a failed step is retried at the geometric midpoint sqrt(p_done p_try) down
  to a ratio floor, and the walk ends at the highest p that converged (the bang-bang solve
  starts there), or earlier at a target where the caller's `done` says so (e.g. the
  bang-bang problem already converges from it).
- `walk_to_bang_bang`: the walk, then the exact bang-bang solve from the smoothed solution:
  at the walk's end, or already at every target p >= bang_bang_from (the first that
  converges ends the walk).
- `jumped`: the rate test a walk uses to refuse a step that left its family.
"""
from __future__ import annotations

import math

import numpy as np


def fuel_starts(make_start, residual_norm, lambda_m0_values, scale_factors, c: float,
                thrust: float) -> list:
    """[(residual norm, z)] best first: z = make_start(k, lambda_m0) for every lambda_m0 and
    k = k0 f, f in scale_factors. residual_norm(z) is inf for a failed propagation."""
    out = []
    for lm0 in lambda_m0_values:
        k0 = (1.0 - lm0) / (c * thrust)
        for f in scale_factors:
            z = make_start(k0 * f, lm0)
            out.append((residual_norm(z), z))
    out.sort(key=lambda a: a[0])
    return out


def first_converged(starts, solve, tries: int):
    """The first converged solve(z) over the best `tries` ranked starts, else None.
    solve(z) -> a result with `.converged`."""
    for _, z in starts[:tries]:
        r = solve(z)
        if r.converged:
            return r
    return None


def doubling(p0: float, p_max: float) -> list:
    """p0 2, p0 4, ... capped at p_max (empty when p0 >= p_max)."""
    out, p = [], p0
    while p < p_max:
        p = min(2.0 * p, p_max)
        out.append(p)
    return out


def continue_smoothing(step, z, p_done, schedule, min_step_ratio: float, on_step=None,
                       done=None, regrow: float | None = None):
    """(z, p_done) after walking p through `schedule` (ascending).

    step(z, p) -> (converged, z_new, info); on_step(p, info) after each converged step.
    p_done: the p that z solves (None: z is a start that solves none; then a failed first
    step ends the walk, as there is nothing to refine from). done(z, p) -> bool, called when
    a target p of the schedule is reached: True ends the walk there.

    regrow: None: after a refined step converges, the next try is the target again. A
    factor g > 1: after the first refinement the walk keeps a step h in log p (the refined
    step), multiplies it by g after each converged step and halves it after each failed one,
    trying min(target, p_done e^h) (targets stay waypoints, and h carries over to the next
    one), so where the family needs short steps the walk does not pay a failed try for
    every converged one (a failed Newton costs several converged ones)."""
    h = None
    for p_target in schedule:
        p_try = p_target if h is None else min(p_target, p_done * math.exp(h))
        while True:
            converged, z_new, info = step(z, p_try)
            if converged:
                z, p_done = z_new, p_try
                if on_step is not None:
                    on_step(p_try, info)
                if h is not None:
                    h *= regrow
                if p_try >= p_target:
                    break
                p_try = p_target if h is None else min(p_target, p_done * math.exp(h))
                continue
            if p_done is None:
                break
            p_mid = math.sqrt(p_done * p_try)
            if p_mid / p_done < min_step_ratio:
                break
            p_try = p_mid
            if regrow is not None:
                h = math.log(p_mid / p_done)
        if p_done is None or p_done < p_target:
            break       # stalled: the caller goes on from the highest p that converged
        if done is not None and done(z, p_done):
            break
    return z, p_done


def walk_to_bang_bang(step, z, p_done, schedule, min_step_ratio: float, solve_bang_bang,
                      on_step=None, regrow: float | None = None,
                      bang_bang_from: float = math.inf, on_failed_try=None,
                      converged=lambda r: r.converged):
    """(bang-bang result, the smoothed z it was solved from, that z's p).

    The walk is continue_smoothing(step, z, p_done, schedule, min_step_ratio, on_step, done,
    regrow); at every target p >= bang_bang_from, done tries solve_bang_bang(z) (a result r
    with converged(r)), and the first that converges ends the walk (on_failed_try(p, r) after
    each that does not). The walk's end is solved unless its p was tried already. With
    bang_bang_from = inf (the default) bang-bang is solved once, from the walk's end."""
    tried = {}

    def done(zp, p):
        if p < bang_bang_from:
            return False
        tried[p] = solve_bang_bang(zp)
        if not converged(tried[p]) and on_failed_try is not None:
            on_failed_try(p, tried[p])
        return converged(tried[p])

    z, p = continue_smoothing(step, z, p_done, schedule, min_step_ratio, on_step, done, regrow)
    return (tried[p] if p in tried else solve_bang_bang(z)), z, p


def jumped(history, log_p: float, value: float, factor: float, floor: float = 1e-7) -> bool:
    """Whether a converged step to (log_p, value) changes `value` (e.g. m_f) per unit ln p
    by more than factor x the previous step's rate + floor: Newton has left the family for
    another extremal. history: [(ln p, value)] of the accepted steps, oldest first; with fewer
    than two there is no rate to compare, so never a jump."""
    if len(history) < 2:
        return False
    (l0, v0), (l1, v1) = history[-2], history[-1]
    return abs(value - v1) / (log_p - l1) > factor * abs(v1 - v0) / (l1 - l0) + floor


def ranked_norm(F, ok: bool) -> float:
    return float(np.linalg.norm(F)) if ok else np.inf
