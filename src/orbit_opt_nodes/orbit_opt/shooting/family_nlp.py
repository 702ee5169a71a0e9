"""The parametric NLP over chi on a tracked family of extremals (paper 001 section 5.4.3):
maximise value(chi) (m_f) with SLSQP, every point a converged solution tracked from the last
one (tracking.py), for any dynamics.

The dynamics brings `evaluate(chi) -> Evaluation` (converged or not, the value, its gradient
in chi, whatever it wants back) and the variable scaling. SLSQP runs on y, chi = offset +
y * scale (offset None: chi = y * scale). Around it:
- a cache of evaluations keyed by y (rounded to key_decimals, or exact);
- a failed point costs failed_cost (larger than any -value), so the line search backs off;
- bounds on chi, components held fixed, an optional trust box of half-width trust_radius
  (in y) around the start, linear constraints a . chi <= b;
- an optional wall budget: once it has run out, a new point stops the NLP (stop "budget");
- an optional stall rule: once stall_evaluations new points in a row (failed ones too) have
  not raised the best value by more than stall_gain, the NLP stops (stop "stalled"). Near a
  family's edge SLSQP creeps: measured on the GTO -> L1 halo, its last 0.0001 kg cost 123 s
  of failed and tracked points (docs/benchmarks.md);
- the best converged feasible point seen (optionally seeded with the start) is returned when
  SLSQP stopped on a failed point or ran out of budget, and, with keep="if_not_worse", also
  when the final point is worse than it (keep="final": the final point whenever it converged).

`recentred` runs such a maximisation in rounds, each in a trust box around the last round's
end, re-centred while a round ends on its box edge (or ran out of iterations while still
gaining), for families too nonlinear in chi for long tracked steps.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from scipy.optimize import minimize


@dataclass
class Evaluation:
    """One point of the family. gradient: d value / d chi (finite; None for a failed point
    gives a zero SLSQP gradient).

    Parameters
    ----------
    ok : bool
        Whether the point converged (is on the family).
    value : float, optional
        The maximised value there (e.g. m_f, in the caller's units); NaN if not ok.
    gradient : array (n,) or None, optional
        d value / d chi, in value units per chi unit.
    payload : object, optional
        Whatever the caller wants back (e.g. the solution).
    """
    ok: bool
    value: float = math.nan
    gradient: np.ndarray | None = None
    payload: Any = None


@dataclass
class FamilyOptimum:
    """The result of maximise: the point returned and how the NLP ended.

    Parameters
    ----------
    chi : array (n,)
        The point returned, in chi units.
    value : float
        Its value.
    gradient : array (n,) or None
        Its d value / d chi.
    payload : object
        Its Evaluation.payload.
    nit : int
        SLSQP iterations (-1: stopped by the budget).
    evaluations : int
        Distinct points evaluated (cache entries).
    wall_s : float
        Wall time since t_start [s].
    message : str
        SLSQP's message (or the budget's).
    success : bool
        SLSQP's success flag (False when stopped by the budget).
    stopped : str or None
        None | "budget" | "stalled" (the stall rule) | "off_family" (SLSQP ended on a failed
        point).
    from_best : bool
        The returned point is the best seen, not SLSQP's final one.
    history : list, optional
        (chi, value, ok) per evaluation, in order (value NaN when not ok).
    """
    chi: np.ndarray
    value: float
    gradient: np.ndarray | None
    payload: Any
    nit: int                  # SLSQP iterations (-1: stopped by the budget)
    evaluations: int          # distinct points evaluated (cache entries)
    wall_s: float
    message: str              # SLSQP's message
    success: bool             # SLSQP's success flag (False when stopped by the budget)
    stopped: str | None       # None | "budget" | "stalled" | "off_family" (ended on a failed point)
    from_best: bool           # the returned point is the best seen, not SLSQP's final one
    history: list = field(default_factory=list)   # (chi, value, ok) per evaluation, in order


class NoConvergedPoint(RuntimeError):
    """The NLP ended without one converged point (not even its start): the candidate fails,
    the request is not invalid.
    """


class _Budget(Exception):
    pass


class _Stalled(Exception):
    pass


def maximise(evaluate: Callable, chi0, bounds, scale, *, offset=None, fixed=None,
             trust_radius: float | None = None, linear=(), maxiter: int = 40,
             ftol: float = 1e-9, failed_cost: float = 1e3, key_decimals: int | None = None,
             max_wall_s: float | None = None, t_start: float | None = None,
             best0: tuple | None = None, feasible: Callable | None = None,
             keep: str = "final", clip_final: bool = False,
             feas_tol: float = 1e-9, stall_gain: float | None = None,
             stall_evaluations: int = 4) -> FamilyOptimum:
    """SLSQP over chi maximising evaluate(chi).value.

    bounds: (lo, hi) per chi component; fixed: bool per component held at chi0; linear:
    [(a, b)] meaning a . chi <= b; best0: (chi, Evaluation) of a converged start that counts
    as the best so far; feasible(chi) -> bool (default: within bounds and the linear
    constraints up to feas_tol); clip_final: evaluate SLSQP's final y clipped to the bounds.
    Raises NoConvergedPoint when the best point is needed and there is none.

    Parameters
    ----------
    evaluate : callable
        evaluate(chi) -> Evaluation.
    chi0 : array (n,)
        The start, in chi units.
    bounds : list of (float, float)
        (lo, hi) per chi component.
    scale : array (n,)
        chi = offset + y scale: SLSQP's variable y is chi in these units.
    offset : array (n,), optional
        None: chi = y scale.
    fixed : array (n,) of bool, optional
        Components held at chi0.
    trust_radius : float, optional
        Half-width of a box around the start, in y (None: the bounds only).
    linear : iterable of (array (n,), float), optional
        Constraints a . chi <= b.
    maxiter : int, optional
        SLSQP iterations.
    ftol : float, optional
        SLSQP's ftol on the cost -value.
    failed_cost : float, optional
        Cost of a failed point (larger than any -value), so the line search backs off.
    key_decimals : int, optional
        Round y to this many decimals for the cache key (None: exact).
    max_wall_s : float, optional
        Wall budget [s] from t_start: once spent, the next new point stops the NLP.
    t_start : float, optional
        time.perf_counter() at the start of the budget (default: now).
    best0 : tuple, optional
        (chi, Evaluation) of a converged start counted as the best so far.
    feasible : callable, optional
        feasible(chi) -> bool for the best-point bookkeeping.
    keep : str, optional
        "final" (SLSQP's final point whenever it converged) or "if_not_worse" (the best seen
        when the final point is worse).
    clip_final : bool, optional
        Evaluate SLSQP's final y clipped to the bounds.
    feas_tol : float, optional
        Tolerance of the default feasibility test, in chi units.
    stall_gain : float, optional
        The stall rule's gain, in value units (None: no stall rule).
    stall_evaluations : int, optional
        New points in a row (failed ones too) without that gain that stop the NLP.

    Returns
    -------
    FamilyOptimum
        The point returned and how the NLP ended.

    Raises
    ------
    NoConvergedPoint
        When the NLP stopped (budget, or SLSQP ended on a failed point) and no converged
        feasible point was seen.
    ValueError
        For an unknown keep.
    """
    if keep not in ("final", "if_not_worse"):
        raise ValueError(f"keep must be 'final' or 'if_not_worse', got {keep!r}")
    t_start = time.perf_counter() if t_start is None else t_start
    scale = np.asarray(scale, float)
    n = len(scale)
    lo_x = np.array([b[0] for b in bounds], float)
    hi_x = np.array([b[1] for b in bounds], float)

    def to_y(x):
        x = np.asarray(x, float)
        return x / scale if offset is None else (x - offset) / scale

    def to_x(y):
        y = np.asarray(y, float)
        return y * scale if offset is None else offset + y * scale

    def default_feasible(x):
        return (bool(np.all(x >= lo_x - feas_tol) and np.all(x <= hi_x + feas_tol)) and
                all(float(np.dot(a, x)) <= b + feas_tol for a, b in linear))

    is_feasible = feasible or default_feasible
    cache = {}
    history = []
    best = [None if best0 is None else (np.array(best0[0], float), best0[1])]
    # the stall rule: the value last counted as a gain, and new points since
    stall = [-math.inf if best0 is None else best0[1].value, 0]

    def point(y):
        key = tuple(np.round(y, key_decimals)) if key_decimals is not None \
            else tuple(float(v) for v in y)
        if key not in cache:
            if max_wall_s is not None and cache and time.perf_counter() - t_start > max_wall_s:
                raise _Budget()
            x = to_x(y)
            e = evaluate(x)
            history.append((x.copy(), e.value if e.ok else math.nan, bool(e.ok)))
            if e.ok:
                jac = -e.gradient * scale
                if is_feasible(x) and (best[0] is None or e.value > best[0][1].value):
                    best[0] = (x, e)
            else:
                jac = np.zeros(n) if e.gradient is None else -e.gradient * scale
            cache[key] = (x, e, -e.value if e.ok else failed_cost, jac)
            if stall_gain is not None:
                if best[0] is not None and best[0][1].value > stall[0] + stall_gain:
                    stall[:] = [best[0][1].value, 0]
                else:
                    stall[1] += 1
                if stall[1] >= stall_evaluations:
                    raise _Stalled()
        return cache[key]

    y0 = to_y(chi0)
    y_lo, y_hi = to_y(lo_x), to_y(hi_x)
    hold = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool)
    y_bounds = []
    for j in range(n):
        if hold[j]:
            y_bounds.append((y0[j], y0[j]))
        elif trust_radius is None:
            y_bounds.append((y_lo[j], y_hi[j]))
        else:
            y_bounds.append((max(y_lo[j], y0[j] - trust_radius),
                             min(y_hi[j], y0[j] + trust_radius)))
    cons = []
    for a, b in linear:
        a = np.asarray(a, float)
        w = a * scale                       # a . chi = w . y (+ a . offset)
        c = b if offset is None else b - float(np.dot(a, offset))
        cons.append({"type": "ineq", "fun": (lambda y, w=w, c=c: c - w @ y),
                     "jac": (lambda y, w=w: -w)})
    stopped, nit, message, success = None, -1, "", False
    final = None
    try:
        opt = minimize(lambda y: point(y)[2], y0, jac=lambda y: point(y)[3], method="SLSQP",
                       bounds=y_bounds, constraints=cons,
                       options={"maxiter": maxiter, "ftol": ftol})
        nit, message, success = int(getattr(opt, "nit", 0)), str(opt.message), bool(opt.success)
        y = np.clip(opt.x, y_lo, y_hi) if clip_final else opt.x
        e = point(y)[1]
        final = (to_x(y), e)      # chi of this y (a cache hit may be another y within 1e-14)
        if not e.ok:
            stopped = "off_family"
    except _Budget:
        stopped, nit, success = "budget", -1, False
        message = f"stopped: wall-time budget {max_wall_s:g} s"
    except _Stalled:
        stopped, nit, success = "stalled", -1, False
        message = (f"stopped: {stall_evaluations} new points without a gain of "
                   f"{stall_gain:g}")
    use_best = stopped is not None or (
        keep == "if_not_worse" and best[0] is not None and final[1].value < best[0][1].value)
    if use_best:
        if best[0] is None:
            raise NoConvergedPoint("no converged point in the NLP")
        x, e = best[0]
    else:
        x, e = final
    return FamilyOptimum(np.array(x, float), float(e.value), e.gradient, e.payload, nit,
                         len(cache), time.perf_counter() - t_start, message, success, stopped,
                         use_best, history)


def recentred(run_round: Callable, start, *, scaled: Callable, periodic, radius: float,
              rounds: int, maxiter: int, gain: Callable, next_start: Callable,
              min_gain: float = 1e-9, limit_gain: float | None = 1e-4,
              stop_failed: float | None = None, max_radius: float | None = None,
              min_radius: float | None = None):
    """The last round's result after up to `rounds` rounds of run_round(start, radius) -> r
    (with r.chi, r.nfev, r.nit, r.history, r.success; r.rounds is set), each in a box of
    half-width radius in scaled chi (scaled(chi) in [0, 1]; `periodic`: a mask of components
    without an edge).

    A new round starts from next_start(r) while the round ended on its box edge, or stalled
    (r.stopped == "stalled", maximise's stall rule), or, with limit_gain not None, on its
    iteration limit (maxiter) inside the box having gained (gain(r, start) in the value's
    units) at least limit_gain. It stops when the round moved less than 1e-9, gained less
    than min_gain, or (stop_failed) had at least that fraction of failed evaluations.
    The box adapts like a trust region when max_radius / min_radius allow: it doubles after
    a round that ended on its edge (up to max_radius), and a round that stalled without
    min_gain is tried again from its end in a box half as wide (down to min_radius) before
    the run stops. r.nfev, r.nit and r.history are replaced by the totals of all rounds.

    Parameters
    ----------
    run_round : callable
        run_round(start, radius) -> r, one trust-box maximisation from start.
    start : object
        The first round's start (with .chi).
    scaled : callable
        scaled(chi) -> chi mapped to [0, 1] by the box.
    periodic : array (n,) of bool
        Components without an edge (phases).
    radius : float
        The first round's box half-width, in scaled chi.
    rounds : int
        Most rounds.
    maxiter : int
        Each round's SLSQP iteration limit.
    gain : callable
        gain(r, start) -> the value gained by the round.
    next_start : callable
        next_start(r) -> the next round's start.
    min_gain : float, optional
        Smallest gain that continues (value units).
    limit_gain : float or None, optional
        Gain that continues after a round stopped by maxiter inside its box (None: never).
    stop_failed : float or None, optional
        Fraction of failed evaluations that stops (None: off).
    max_radius, min_radius : float, optional
        The box's widest and narrowest half-widths (None: radius, a fixed box).

    Returns
    -------
    object
        The last round's r, with nfev, nit and history the totals over all rounds, and
        rounds the number of rounds run.
    """
    hi_r = radius if max_radius is None else max(radius, max_radius)
    lo_r = radius if min_radius is None else min(radius, min_radius)
    cur, rad = start, radius
    total_nfev, total_nit, hist = 0, 0, []
    r = None
    for k in range(rounds):
        r = run_round(cur, rad)
        total_nfev += r.nfev
        total_nit += r.nit
        hist += r.history
        s_new, s_old = scaled(r.chi), scaled(cur.chi)
        moved = np.max(np.abs(s_new - s_old))
        inside = periodic | ((s_new > 1e-9) & (s_new < 1 - 1e-9))   # a phase has no edge
        on_edge = np.any((np.abs(np.abs(s_new - s_old) - rad) < 1e-6) & inside)
        g = gain(r, cur)
        cur = next_start(r)
        failed = (r.nfev - len(r.history)) / max(r.nfev, 1)
        out_of_iterations = limit_gain is not None and not r.success and r.nit >= maxiter \
            and g >= limit_gain
        # a stalled round ended without converging: a fresh SLSQP from its best point
        stalled = getattr(r, "stopped", None) == "stalled"
        if stalled and g < min_gain and rad > lo_r:
            rad = max(rad / 2, lo_r)      # its steps were too long for the family
            continue
        if not (on_edge or out_of_iterations or stalled) or moved < 1e-9 or g < min_gain or \
                (stop_failed is not None and failed >= stop_failed):
            break
        if on_edge:
            rad = min(2 * rad, hi_r)
    r.nfev, r.nit, r.history, r.rounds = total_nfev, total_nit, hist, k + 1
    return r
