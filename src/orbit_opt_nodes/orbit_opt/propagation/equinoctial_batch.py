"""SIMD (heyoka batch-mode) bang-bang propagation of many rows at once, same semantics as
propagate.MEEPropagator.propagate.

How heyoka's batch integrator treats terminal events (read from heyoka's
src/taylor_adaptive_batch.cpp, propagate_until_impl, and checked here): every lane chooses
its own timestep and finds its own event roots; a terminal event in lane i clamps only lane
i's step to the root; but propagate_until() *returns* after the first batch step in which any
lane had a stopping terminal event (the other lanes have just taken an ordinary step, outcome
`success`) or after all lanes reached their final time. Since a Taylor step has no memory
(its size comes only from the current state's Taylor coefficients), returning to Python and
calling propagate_until() again does not change any lane's step sequence: each lane follows
the step sequence a scalar integrator would take (measured: bit-identical states).

So the lanes are driven independently from Python ("lane refill", option (c) of the brief):
  * after each return, every lane whose outcome is a switching event flips its own throttle
    (pars[2, lane]) exactly as the scalar loop does; a guard event, a step budget, a non-finite
    state or the end of the transfer finishes the row in that lane, and the next row of the
    queue is loaded into the lane at once (state, time (0, 0), throttle, per-lane cooldown
    reset);
  * the end of a transfer is itself a terminal event (`1e-3 (t / par[3] - 1)`, par[3] = t_f of
    the lane's row; small and linear so that it leaves heyoka's step-size control alone, see the
    side finding below; propagate_until's limit is t_f (1 + 1e-12)) so a lane that reaches
    t_f returns control immediately and is refilled, instead of idling through zero-length
    steps until some other lane has an event (the variant with an exact propagate_until(t_f)
    limit per lane is kept as `stop_event=False`). The transfer then ends at the event's root
    (within an ulp or so of t_f) instead of at t_f exactly; this is far below the integration
    error and changes J_mod by ~1e-15 relative (measured: same agreement as stop_event=False).
  * lanes with no row left are parked at t = 0 with final time 0 (zero-length steps).

Measured (bench/evaluator_batch.py, paper000-global, tol 1e-10, batch size 4 =
hy.recommended_simd_size() on this AVX-512 machine; 8 measured no faster; 2 shared cores):
  * speed, same rows scalar/batch alternated block by block: random rows x2.8 (exact t_f) to
    x3.1 (t_f event) per CPU second, near-optimal rows x2.6 (load average ~3.7 on 2 cores:
    scalar 389/s, batch 1090-1190/s per CPU s); at load ~0.8: scalar 595/s, batch 1858/s.
    Calls with few rows pay for the lanes draining at the end: x2.3 for 10 rows per call,
    x2.7 for 25, x2.9 for 100 (lane utilisation 81 % without the t_f event, 99.6 % with it).
  * agreement with the scalar evaluator: the Taylor steps are bit-identical (same generated
    code per lane); event roots can differ by an ulp (1e-15 TU) and that grows along the arcs.
    Random rows: 0 status / switch-count mismatches in 1000, max |dJ| 2e-14 (rel 1.4e-14).
    Near-optimal rows (J 1e-8 .. 1): max |dJ| 4.6e-12 (rel 2.2e-5 on the J = 9e-9 row), 1 of
    201 rows with another switch count (a near-tangent switch). The scalar evaluator against
    itself with chi moved by one ulp: max |dJ| 6.6e-12 (rel 1.2e-4), 1 status mismatch - the
    same size; both are far below the tol-1e-10 integration error of J (1e-8 on those rows
    against a tol-1e-13 reference).
  * a row's result does not depend on its lane, its neighbours, the batch size or how rows
    are split into calls (bit-identical), as TransferEvaluator.batch promises.
Side finding: heyoka's step-size control includes the event functions, so the switching
events shrink the steps (a coast arc: 46 steps without the S events, 164 with). Scaling the
event function down (eps * S) saves steps (eps 1e-3: -25 % steps, but J error x6 against a
tol-1e-13 reference; eps 1e-12: switches missed) - not a free gain, not used here.
"""
from __future__ import annotations

import copy
from functools import lru_cache

import heyoka as hy
import numpy as np

from orbit_opt.dynamics import equinoctial as mee_indirect
from orbit_opt.dynamics.equinoctial import PAR_C, PAR_THROTTLE, PAR_U_MAX
from orbit_opt.propagation import equinoctial_integrators
from orbit_opt.propagation.cache import enable_disk_cache
from orbit_opt.propagation.equinoctial import Arc, GuardSettings, PropagationResult, Status

PAR_T_STOP = 3          # batch integrator only: t_f of the lane's row (end-of-transfer event)

EV_T_STOP = 4           # index of the t_f event 1e-3 (t / par[3] - 1), after jit's 4 events

_SUCCESS = int(hy.taylor_outcome.success)

_TIME_LIMIT = int(hy.taylor_outcome.time_limit)

_STEP_LIMIT = int(hy.taylor_outcome.step_limit)

_ERR_NF = int(hy.taylor_outcome.err_nf_state)

def default_batch_size() -> int:
    return int(hy.recommended_simd_size())

@lru_cache(maxsize=None)
def mee_batch_integrator(tol: float, mass_floor: float, p_floor: float, batch_size: int,
                         stop_event: bool = True):
    """Template batch integrator; events in equinoctial_integrators.mee_integrator's order
    (+ the t_f event)."""
    enable_disk_cache()
    s = mee_indirect.system()
    neg, pos = hy.event_direction.negative, hy.event_direction.positive
    events = [
        hy.t_event_batch(s.switching_function, direction=pos),
        hy.t_event_batch(s.switching_function, direction=neg),
        hy.t_event_batch(s.x[6] - mass_floor, direction=neg),
        hy.t_event_batch(s.x[0] - p_floor, direction=neg),
    ]
    if stop_event:
        # Scaled to |.| <= 1e-3 and linear in t: heyoka's step-size control includes the event
        # functions' Taylor coefficients (measured: an event t - 1e6 halves the step count and
        # costs 5e-6 of accuracy), so a plain t - t_f (|.| up to ~40) would change the steps.
        events.append(hy.t_event_batch(1e-3 * (hy.time / hy.par[PAR_T_STOP] - 1.0),
                                       direction=pos))
    return hy.taylor_adaptive_batch(list(zip(s.x + s.lam, s.rhs)), np.ones((14, batch_size)),
                                    pars=np.zeros((4 if stop_event else 3, batch_size)),
                                    tol=tol, t_events=events)

class _Lane:
    __slots__ = ("row", "throttle", "arcs", "steps", "tf")

    def __init__(self, row, throttle, tf):
        self.row = row
        self.throttle = throttle
        self.arcs = [Arc(throttle > 0, 0.0, 0.0)]
        self.steps = 0
        self.tf = tf

class MEEBatchPropagator:
    """propagate_many(y0s, tfs) -> [PropagationResult], one heyoka batch integrator per thread."""

    def __init__(self, u_max: float, c: float, tol: float,
                 guards: GuardSettings = GuardSettings(), batch_size: int | None = None,
                 stop_event: bool = True):
        self.guards = guards
        self.tol = tol
        self.batch_size = int(batch_size or default_batch_size())
        self.stop_event = stop_event
        self._ta = copy.copy(mee_batch_integrator(tol, guards.mass_floor, guards.p_floor,
                                                  self.batch_size, stop_event))
        self._ta.pars[PAR_U_MAX, :] = u_max
        self._ta.pars[PAR_C, :] = c
        self._diag = equinoctial_integrators.mee_diagnostics()
        self.u_max = u_max
        self.c = c
        # counters (cumulative): propagate_until calls, batch iterations, lane steps taken
        self.stats = {"calls": 0, "iterations": 0, "lane_steps": 0}

    def utilisation(self) -> float:
        """Lane steps / (batch size * batch iterations) so far: 1 = no idle lane."""
        it = self.stats["iterations"]
        return self.stats["lane_steps"] / (self.batch_size * it) if it else float("nan")

    def switching_many(self, ys) -> np.ndarray:
        """S at each row of ys (n, 14), vectorised cfunc call."""
        n = len(ys)
        pars = np.empty((3, n))
        pars[0], pars[1], pars[2] = self.u_max, self.c, 0.0
        return self._diag(np.ascontiguousarray(np.asarray(ys, float).T), pars=pars)[1]

    def propagate_many(self, y0s, tfs) -> list[PropagationResult]:
        y0s = np.atleast_2d(np.asarray(y0s, float))
        tfs = np.asarray(tfs, float).reshape(-1)
        n = len(y0s)
        out: list[PropagationResult | None] = [None] * n
        valid = np.all(np.isfinite(y0s), axis=1) & np.isfinite(tfs) & (tfs > 0)
        for k in np.flatnonzero(~valid):
            out[k] = PropagationResult(Status.INVALID_INPUT, 0.0, y0s[k])
        todo = list(np.flatnonzero(valid)[::-1])      # pop() from the end = row order
        thr0 = np.zeros(n)
        if valid.any():
            thr0[valid] = np.where(self.switching_many(y0s[valid]) > 0, 1.0, 0.0)

        B = self.batch_size
        ta = self._ta
        g = self.guards
        state, pars = ta.state, ta.pars
        lanes: list[_Lane | None] = [None] * B
        tlim = np.zeros(B)
        # stop_event: the limit lies just past t_f so the t_f event fires inside the last step;
        # were its root ever missed the lane would end at t_f (1 + 1e-12), not run on.
        far = 1.0 + 1e-12 if self.stop_event else 1.0

        def load(i, hi, lo):
            if todo:
                k = int(todo.pop())
                state[:, i] = y0s[k]
                pars[PAR_THROTTLE, i] = thr0[k]
                if self.stop_event:
                    pars[PAR_T_STOP, i] = tfs[k]
                tlim[i] = far * tfs[k]
                lanes[i] = _Lane(k, thr0[k], tfs[k])
            else:
                lanes[i] = None
                tlim[i] = 0.0
            hi[i] = 0.0
            lo[i] = 0.0
            ta.reset_cooldowns(i)

        hi, lo = (a.copy() for a in ta.dtime)
        for i in range(B):
            load(i, hi, lo)
        ta.set_dtime(hi, lo)

        while any(lane is not None for lane in lanes):
            budget = min(g.max_steps - ln.steps for ln in lanes if ln is not None)
            ta.propagate_until(tlim, max_steps=max(1, budget))
            res = ta.propagate_res
            times = ta.time
            st = self.stats
            counts = [r[3] for r in res]
            st["calls"] += 1
            st["iterations"] += max(counts)
            st["lane_steps"] += sum(counts)
            reload = []
            for i in range(B):
                ln = lanes[i]
                if ln is None:
                    continue
                oc = int(res[i][0])
                ln.steps += res[i][3]
                t = float(times[i])
                status = None
                if oc == _SUCCESS:
                    # interrupted by another lane's event; the scalar loop would have stopped
                    # here with step_limit if this lane's budget is used up
                    if ln.steps < g.max_steps:
                        continue
                    status = Status.STEP_BUDGET
                elif oc == _TIME_LIMIT or oc == _STEP_LIMIT:
                    if t == tlim[i]:     # exact limit (stop_event=False; else a missed t_f root)
                        status = Status.OK
                    elif oc == _STEP_LIMIT and ln.steps >= g.max_steps:
                        status = Status.STEP_BUDGET
                    else:
                        continue
                elif oc == _ERR_NF:
                    status = Status.NON_FINITE
                else:
                    ev = -oc - 1
                    if ev in (equinoctial_integrators.EV_SWITCH_ON,
                              equinoctial_integrators.EV_SWITCH_OFF):
                        new = 1.0 if ev == equinoctial_integrators.EV_SWITCH_ON else 0.0
                        if new != ln.throttle:
                            ln.arcs[-1].t_end = t
                            ln.arcs.append(Arc(new > 0, t, t))
                            ln.throttle = new
                            pars[PAR_THROTTLE, i] = new
                            if len(ln.arcs) > 2 * g.max_switches:
                                status = Status.TOO_MANY_SWITCHES
                        if status is None:
                            continue
                    elif ev == EV_T_STOP:
                        status = Status.OK
                    elif ev == equinoctial_integrators.EV_MASS_FLOOR:
                        status = Status.MASS_FLOOR
                    elif ev == equinoctial_integrators.EV_P_FLOOR:
                        status = Status.P_FLOOR
                    else:
                        status = Status.NON_FINITE
                y = np.array(state[:, i])
                if status == Status.OK and not np.all(np.isfinite(y)):
                    status = Status.NON_FINITE
                arcs = ln.arcs
                arcs[-1].t_end = t
                if arcs[0].t_end == arcs[0].t_start and len(arcs) > 1:
                    arcs.pop(0)
                r = PropagationResult(status, t, y, arcs, ln.steps)
                r.throttle = ln.throttle    # final throttle (H_f needs it; scalar: prop.throttle)
                out[ln.row] = r
                reload.append(i)
            if reload:
                hi, lo = (a.copy() for a in ta.dtime)
                for i in reload:
                    load(i, hi, lo)
                ta.set_dtime(hi, lo)
        return out
