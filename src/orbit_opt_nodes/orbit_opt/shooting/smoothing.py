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
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RouteOptions:
    """The settings every dynamics' route shares, from the energy solution to bang-bang
    (fuel_starts, first_converged, continue_smoothing, walk_to_bang_bang). Each dynamics
    extends it with its own (interplanetary.leg_route.TwoBodyRouteOptions,
    cr3bp.leg.CR3BPRouteOptions) and sets its defaults.

    Parameters
    ----------
    lambda_m0_values : tuple of float, optional
        lambda_m(t0) values of the fuel starts.
    scale_factors : tuple of float, optional
        Factors of k0 = (1 - lambda_m0) / (c T_max) of the fuel starts.
    newton_tries : int, optional
        Best-ranked fuel starts tried.
    p_max : float, optional
        Last p of the smoothing continuation (eq. 30): the walk's targets are 2, 4, ... p_max
        (doubling from p = 1).
    min_step_ratio : float, optional
        Refinement floor on p_try / p_done.
    regrow : float or None, optional
        Step control after a refinement (continue_smoothing; None: back to the target).
    bang_bang_from : float, optional
        Lowest target p from which the bang-bang problem is tried during the walk (inf: only
        from the walk's end).
    ftol : float, optional
        The shooters' residual tolerance.
    """
    lambda_m0_values: tuple = (0.5, 0.2, 0.8, 0.1, 0.9)
    scale_factors: tuple = (1.0, 0.5, 2.0, 0.25, 4.0)
    newton_tries: int = 4
    p_max: float = 1024.0
    min_step_ratio: float = 1.02
    regrow: float | None = None
    bang_bang_from: float = math.inf
    ftol: float = 1e-10


def fuel_starts(make_start, residual_norm, lambda_m0_values, scale_factors, c: float,
                thrust: float) -> list:
    """[(residual norm, z)] best first: z = make_start(k, lambda_m0) for every lambda_m0 and
    k = k0 f, f in scale_factors. residual_norm(z) is inf for a failed propagation.

    k0 = (1 - lambda_m0) / (c T_max) in internal units (m0 = 1): it makes the energy primer
    |lambda_v| = |a_c| ~ T_max / m meet the fuel switching condition rho = 0 on a thrust arc
    (module docstring).

    Parameters
    ----------
    make_start : callable
        make_start(k, lambda_m0) -> z, the fuel unknowns (e.g. [k lambda_r, k lambda_v,
        lambda_m0] from the energy solution).
    residual_norm : callable
        residual_norm(z) -> float, the fuel residual at the first smoothing parameter (inf if
        the propagation failed).
    lambda_m0_values : iterable of float
        Values of lambda_m(t0) to try.
    scale_factors : iterable of float
        Factors f of k0.
    c : float
        Exhaust velocity, internal units (L/TU).
    thrust : float
        T_max, internal units (m0 L/TU^2).

    Returns
    -------
    list of (float, array)
        (residual norm, z) for every combination, sorted by the norm.
    """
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
    solve(z) -> a result with `.converged`.

    Parameters
    ----------
    starts : list of (float, array)
        Ranked starts, best first (fuel_starts' output).
    solve : callable
        solve(z) -> a result with `.converged`.
    tries : int
        How many of the best starts to try.

    Returns
    -------
    object or None
        The first converged result, or None when none of the tries converges.
    """
    for _, z in starts[:tries]:
        r = solve(z)
        if r.converged:
            return r
    return None


def doubling(p0: float, p_max: float) -> list:
    """p0 2, p0 4, ... capped at p_max (empty when p0 >= p_max).

    Parameters
    ----------
    p0 : float
        The smoothing parameter already solved (eq. 30's p).
    p_max : float
        The last target; the schedule ends exactly on it.

    Returns
    -------
    list of float
        The ascending targets after p0.
    """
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
    every converged one (a failed Newton costs several converged ones).

    Parameters
    ----------
    step : callable
        step(z, p) -> (converged, z_new, info): one solve of the smoothed problem at p.
    z : array
        The unknowns at p_done.
    p_done : float or None
        The p that z solves (eq. 30's continuation parameter).
    schedule : list of float
        Ascending target values of p (e.g. doubling(p0, p_max)).
    min_step_ratio : float
        Smallest ratio p_try / p_done a failed step is refined down to (> 1).
    on_step : callable, optional
        on_step(p, info) after each converged step.
    done : callable, optional
        done(z, p) -> bool at each reached target; True ends the walk.
    regrow : float or None, optional
        The step-growth factor g described above; None: retry the target after a refinement.

    Returns
    -------
    z : array
        The unknowns at the highest p that converged.
    p_done : float or None
        That p (None if not even the first step converged from a start).
    """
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
    bang_bang_from = inf (the default) bang-bang is solved once, from the walk's end.

    Parameters
    ----------
    step, z, p_done, schedule, min_step_ratio, on_step, regrow
        As in continue_smoothing.
    solve_bang_bang : callable
        solve_bang_bang(z) -> r, the exact bang-bang solve (eq. 12) from smoothed unknowns.
    bang_bang_from : float, optional
        Lowest target p at which bang-bang is tried during the walk (default inf: never).
    on_failed_try : callable, optional
        on_failed_try(p, r) after each bang-bang try that does not converge.
    converged : callable, optional
        converged(r) -> bool (default r.converged).

    Returns
    -------
    r : object
        The bang-bang result (converged or not).
    z : array
        The smoothed unknowns it was solved from.
    p : float or None
        Their smoothing parameter.
    """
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
    than two there is no rate to compare, so never a jump.

    Parameters
    ----------
    history : list of (float, float)
        (ln p, value) of the accepted steps, oldest first.
    log_p : float
        ln p of the new step.
    value : float
        Its value (e.g. m_f in m0 units).
    factor : float
        Largest allowed ratio of the new rate to the previous one.
    floor : float, optional
        Absolute rate always allowed (value units per unit ln p; default 1e-7).

    Returns
    -------
    bool
        True: refuse the step.
    """
    if len(history) < 2:
        return False
    (l0, v0), (l1, v1) = history[-2], history[-1]
    if not (log_p > l1 > l0):
        # a re-solve at an accepted p (or steps not ascending) has no rate: not a jump
        # (a CR3BP walk once divided by zero here, ending its candidate's route)
        return False
    return abs(value - v1) / (log_p - l1) > factor * abs(v1 - v0) / (l1 - l0) + floor


def ranked_norm(F, ok: bool) -> float:
    """|F| for ranking starts: the 2-norm, or inf for a failed propagation.

    Parameters
    ----------
    F : array
        A residual vector.
    ok : bool
        Whether its propagation succeeded.

    Returns
    -------
    float
        ||F||_2, or inf.
    """
    return float(np.linalg.norm(F)) if ok else np.inf
