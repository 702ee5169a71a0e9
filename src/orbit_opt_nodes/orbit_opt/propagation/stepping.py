"""The step every scalar bang-bang propagator repeats: propagate_until the final time or the
next terminal event (a switch, a guard), keeping the segment's dense output when asked."""
from __future__ import annotations

import heyoka as hy
import numpy as np

TIME_LIMIT = hy.taylor_outcome.time_limit
STEP_LIMIT = hy.taylor_outcome.step_limit
END, BUDGET = -1, -2         # next_event's answers besides an event index (>= 0)


def next_event(ta, tf: float, steps: int, max_steps: int, record: bool, segments: list,
               throttle: float) -> tuple[int, int]:
    """One propagate_until(tf) of the integrator ta from its current state.

    Parameters
    ----------
    ta : heyoka.taylor_adaptive
        The integrator, with its terminal events.
    tf : float
        Final time (the integrator's time unit).
    steps, max_steps : int
        Taylor steps taken so far, and the budget of the whole propagation.
    record : bool
        Keep the segment's dense output: (t_start, t_end, throttle, c_output) is appended to
        `segments`.
    throttle : float
        The throttle of the segment (for the record).

    Returns
    -------
    event : int
        END at tf, BUDGET when the step budget ran out, else the index of the terminal event
        that stopped the step (heyoka's outcome -(index + 1)).
    steps : int
        Taylor steps taken so far, this segment's included.
    """
    t_seg = ta.time
    oc, _, _, n, c_out, _ = ta.propagate_until(tf, max_steps=max(1, max_steps - steps),
                                               c_output=record)
    steps += n
    if record:
        segments.append((t_seg, ta.time, throttle, c_out))
    if oc == TIME_LIMIT:
        return END, steps
    if oc == STEP_LIMIT:
        return BUDGET, steps
    return -int(oc) - 1, steps


def propagate_grid(ta, grid, max_steps: int):
    """ta.propagate_grid(grid) with the grid's first point taken exactly from the
    integrator's own time: heyoka refuses a grid that does not start there, and a time summed
    arc by arc (or read back from ta.time, which heyoka keeps in double-length) can differ
    from the caller's value in the last bit.

    Parameters
    ----------
    ta : heyoka.taylor_adaptive
        The integrator, at the grid's start.
    grid : array (n,)
        Non-decreasing output times (the integrator's unit); grid[0] is the current time up to
        rounding.
    max_steps : int
        Taylor step budget.

    Returns
    -------
    tuple
        What heyoka's propagate_grid returns.
    """
    grid = np.array(grid, float)
    t = ta.time
    if not abs(grid[0] - t) <= 1e-12 * max(1.0, abs(t)):     # a caller's bug, not rounding
        raise ValueError(f"propagate_grid: the grid starts at {grid[0]!r}, the integrator "
                         f"is at {t!r}")
    grid[0] = t
    return ta.propagate_grid(grid, max_steps=max_steps)

