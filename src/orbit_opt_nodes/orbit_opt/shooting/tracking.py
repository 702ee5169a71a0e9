"""Walking a family of converged solutions along the straight line in chi.

From a converged state at chi_from to chi_to, each accepted point is a converged solve warm
started from the previous accepted one (optionally through a predictor, e.g. the first-order
z + dz/dchi dchi). The step doubles after a success (at most the whole rest of the way) and
halves after a failure; below 2^-halvings the walk gives up. The dynamics brings only
`solve(chi, guess) -> state or None` (None: not converged).

Two ways to measure a step, kept because each caller's iterates depend on them:
- "whole" (two-body chains): the step is a fraction of the whole line chi_from -> chi_to, the
  point tried is chi_from + s (chi_to - chi_from).
- "remaining" (CR3BP legs): the step is a fraction of what is left from the last accepted
  point cur, the point tried is cur + step (chi_to - cur).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

MODES = ("whole", "remaining")


@dataclass
class Track:
    """The end of a walk: `state` is the last accepted state, at `chi` (chi_to if reached).

    Parameters
    ----------
    state : object
        The last accepted state (whatever the caller's solve returns).
    chi : array (n,)
        Where it is, in the caller's chi units.
    reached : bool
        Whether the walk got to chi_to.
    stop : str
        "reached" | "step" (halved below 2^-halvings) | "deadline" | "tries".
    tries : int
        Solves attempted.
    failures : int
        Of which not converged.
    min_step : float
        The smallest step tried (a fraction, see the module docstring).
    """
    state: Any
    chi: np.ndarray
    reached: bool
    stop: str          # "reached" | "step" (halved below 2^-halvings) | "deadline" | "tries"
    tries: int         # solves attempted
    failures: int      # of which not converged
    min_step: float    # the smallest step tried (fraction, see the module docstring)


def track_line(chi_from, state, chi_to, solve: Callable, *, halvings: int,
               step_of: str = "whole", predictor: Callable | None = None,
               deadline: float | None = None, max_tries: int | None = None,
               clock: Callable = time.perf_counter) -> Track:
    """Walk from (chi_from, state) to chi_to.

    solve(c, guess) -> the converged state at c, or None. guess is predictor(state, chi_of_state,
    c) when a predictor is given, else the last accepted state itself. deadline: a clock()
    value after which no further solve starts (stop "deadline"); max_tries: at most that many
    solves (stop "tries"). The steps are powers of two: 1, 1/2, ..., 2^-halvings.

    Parameters
    ----------
    chi_from : array (n,)
        Where `state` is converged.
    state : object
        The converged state at chi_from.
    chi_to : array (n,)
        The target.
    solve : callable
        solve(c, guess) -> state at c, or None (not converged).
    halvings : int
        Failures halve the step; a step below 2^-halvings ends the walk (>= 0).
    step_of : str, optional
        "whole" (a fraction of chi_to - chi_from) or "remaining" (of chi_to - the last
        accepted point); see the module docstring.
    predictor : callable, optional
        predictor(state, chi_of_state, c) -> guess at c.
    deadline : float, optional
        A clock() value [s for the default clock] after which no solve starts.
    max_tries : int, optional
        Most solves attempted.
    clock : callable, optional
        The clock deadline is compared with (default time.perf_counter).

    Returns
    -------
    Track
        The last accepted state and why the walk stopped.

    Raises
    ------
    ValueError
        For an unknown step_of or halvings < 0.
    """
    if step_of not in MODES:
        raise ValueError(f"step_of must be one of {MODES}, got {step_of!r}")
    if halvings < 0:
        raise ValueError(f"halvings must be >= 0, got {halvings}")
    a = np.array(chi_from, float)
    cur, cur_chi = state, a
    s, step, step_min = 0.0, 1.0, 0.5 ** halvings
    tries = failures = 0
    smallest = 1.0

    def end(stop):
        return Track(cur, cur_chi, stop == "reached", stop, tries, failures, smallest)

    while True:
        if deadline is not None and clock() > deadline:
            return end("deadline")
        if max_tries is not None and tries >= max_tries:
            return end("tries")
        if step_of == "whole":
            s_try = min(1.0, s + step)
            last = s_try >= 1.0
            c = chi_to if last else a + s_try * (chi_to - a)
        else:
            last = step >= 1.0
            c = chi_to if last else cur_chi + step * (chi_to - cur_chi)
        guess = predictor(cur, cur_chi, c) if predictor is not None else cur
        smallest = min(smallest, step)
        tries += 1
        new = solve(c, guess)
        if new is None:
            failures += 1
            step *= 0.5
            if step < step_min * (1.0 - 1e-12):
                return end("step")
            continue
        cur, cur_chi = new, np.array(c, float)
        if last:
            return end("reached")
        if step_of == "whole":
            s = s_try
        step = min(1.0, 2.0 * step)
