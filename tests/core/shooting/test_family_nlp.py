"""shooting/tracking.py and shooting/family_nlp.py on analytic toy families (no propagation):
the straight-line tracker's steps, stops and predictor; the SLSQP driver's optimum, linear
constraint, trust box, fixed components, failed points, budget stop and best-point rules."""
import math

import numpy as np
import pytest

from orbit_opt.shooting import family_nlp
from orbit_opt.shooting.family_nlp import Evaluation, NoConvergedPoint, maximise
from orbit_opt.shooting.tracking import track_line


# --- tracker ------------------------------------------------------------------------------------

def reach_limited(h, wall=math.inf, log=None):
    """A family whose Newton converges only within h of the previous point (and not beyond
    chi = wall); the state is the chi where it converged."""
    def solve(c, prev):
        c = np.asarray(c, float)
        ok = np.max(np.abs(c - prev)) <= h + 1e-12 and np.all(c <= wall)
        if log is not None:
            log.append((c.copy(), bool(ok)))
        return c.copy() if ok else None
    return solve


def test_tracker_reaches_the_end_with_the_steps_it_needs():
    log = []
    t = track_line([0.0], np.array([0.0]), np.array([1.0]), reach_limited(0.3, log=log),
                   halvings=4)
    assert t.reached and t.stop == "reached" and t.chi[0] == 1.0 and t.state[0] == 1.0
    # 1 fails, 1/2 fails, 1/4 ok; then steps double: 0.75 fails, 0.5 ok, ...
    tried = [float(c[0]) for c, _ in log]
    assert tried[:3] == [1.0, 0.5, 0.25] and [ok for _, ok in log][:3] == [False, False, True]
    assert t.tries == len(log) and t.failures == sum(not ok for _, ok in log)
    assert t.min_step == 0.25
    # every accepted point is a whole-line fraction k/2^halvings
    for c, ok in log:
        if ok:
            assert (c[0] * 16) == pytest.approx(round(c[0] * 16), abs=1e-12)


def test_tracker_gives_up_below_two_to_the_minus_halvings():
    t = track_line([0.0], np.array([0.0]), np.array([1.0]), reach_limited(0.1), halvings=3)
    assert not t.reached and t.stop == "step"
    assert t.state[0] == 0.0 and t.chi[0] == 0.0          # nothing accepted: 1/8 > 0.1
    t = track_line([0.0], np.array([0.0]), np.array([1.0]), reach_limited(0.1), halvings=4)
    assert t.reached                                     # 1/16 < 0.1 goes all the way


def test_tracker_stops_at_a_wall_with_the_last_accepted_point():
    t = track_line([0.0], np.array([0.0]), np.array([1.0]), reach_limited(1.0, wall=0.6),
                   halvings=5)
    assert not t.reached and t.stop == "step"
    assert 0.6 - 1.0 / 32 <= t.chi[0] <= 0.6 and t.state[0] == t.chi[0]


def test_tracker_remaining_mode_steps_from_the_last_point():
    log = []
    t = track_line([0.0], np.array([0.0]), np.array([1.0]), reach_limited(0.3, log=log),
                   halvings=4, step_of="remaining", max_tries=50)
    assert t.reached and t.tries < 20
    tried = [float(c[0]) for c, _ in log]
    # 1, 1/2 fail, 1/4 ok -> the next try is half of the remaining 0.75 (not 0.75 of the line)
    assert tried[:4] == [1.0, 0.5, 0.25, 0.25 + 0.5 * 0.75]


def test_tracker_deadline_and_tries():
    clock = iter(np.arange(0.0, 100.0, 1.0))
    t = track_line([0.0], np.array([0.0]), np.array([1.0]), reach_limited(0.05), halvings=6,
                   deadline=2.5, clock=lambda: next(clock))
    assert t.stop == "deadline" and t.tries == 3 and not t.reached
    t = track_line([0.0], np.array([0.0]), np.array([1.0]), reach_limited(0.05), halvings=6,
                   max_tries=5)
    assert t.stop == "tries" and t.tries == 5


def test_tracker_predictor_hook_gives_the_guess():
    """A family z(chi) = 3 chi whose Newton converges only from a guess within 0.1 of the
    root: without a predictor every step must stay short, with the exact one it goes in one."""
    def solve(c, guess):
        z = guess[1] if isinstance(guess, tuple) else guess
        return (np.array(c), 3.0 * np.asarray(c)) if abs(float(z[0]) - 3.0 * c[0]) < 0.1 else None
    s0 = (np.array([0.0]), np.array([0.0]))
    plain = track_line([0.0], s0, np.array([1.0]), solve, halvings=6)
    pred = track_line([0.0], s0, np.array([1.0]), solve, halvings=6,
                      predictor=lambda st, chi, c: st[1] + 3.0 * (np.asarray(c) - chi))
    assert plain.reached and pred.reached
    assert pred.tries == 1 and plain.tries > 10
    assert pred.state[1][0] == pytest.approx(3.0)


def test_tracker_rejects_bad_options():
    with pytest.raises(ValueError):
        track_line([0.0], None, np.array([1.0]), lambda c, g: c, halvings=2, step_of="half")
    with pytest.raises(ValueError):
        track_line([0.0], None, np.array([1.0]), lambda c, g: c, halvings=-1)


# --- NLP driver ---------------------------------------------------------------------------------

PEAK = np.array([30.0, 0.4])
LO, HI = np.array([0.0, 0.0]), np.array([100.0, 1.0])
SCALE = HI - LO


def quadratic(fail=None, calls=None, base=10.0):
    """value = base - ((chi - PEAK) / SCALE)^2 summed, maximum base at PEAK."""
    def evaluate(chi):
        chi = np.asarray(chi, float)
        if calls is not None:
            calls.append(chi.copy())
        if fail is not None and fail(chi):
            return Evaluation(False, payload="failed")
        d = (chi - PEAK) / SCALE
        return Evaluation(True, base - float(d @ d), -2.0 * d / SCALE, chi.copy())
    return evaluate


def test_nlp_finds_the_known_maximum_and_caches():
    calls = []
    o = maximise(quadratic(calls=calls), [70.0, 0.9], list(zip(LO, HI)), SCALE, offset=LO,
                 ftol=1e-12, key_decimals=14)
    assert o.stopped is None and not o.from_best and o.success
    assert np.max(np.abs((o.chi - PEAK) / SCALE)) < 1e-6
    assert o.value == pytest.approx(10.0, abs=1e-12)
    assert o.evaluations == len(calls) == len(o.history)      # no point evaluated twice
    assert np.array_equal(o.payload, o.chi)


def test_nlp_linear_constraint_gives_the_constrained_maximum():
    # chi_0 / 100 + chi_1 <= 0.5 cuts off PEAK (0.3 + 0.4 = 0.7): in scaled units the
    # maximum is PEAK's projection onto u + v = 0.5, (0.2, 0.3)
    a = np.array([0.01, 1.0])
    o = maximise(quadratic(), [10.0, 0.1], list(zip(LO, HI)), SCALE, linear=[(a, 0.5)],
                 ftol=1e-12)
    assert o.chi == pytest.approx([20.0, 0.3], abs=1e-6)
    assert a @ o.chi <= 0.5 + 1e-9


def test_nlp_trust_box_and_fixed_components():
    o = maximise(quadratic(), [70.0, 0.9], list(zip(LO, HI)), SCALE, offset=LO,
                 trust_radius=0.05)
    assert o.chi == pytest.approx([65.0, 0.85], abs=1e-9)   # on the box edge towards PEAK
    o = maximise(quadratic(), [70.0, 0.9], list(zip(LO, HI)), SCALE, fixed=[False, True])
    assert o.chi[1] == 0.9 and o.chi[0] == pytest.approx(30.0, abs=1e-5)


def test_nlp_backs_off_a_failed_region():
    """Below chi_0 = 50 the family is lost (PEAK is there): the line search backs off the
    failed points (cost failed_cost, above any -value: values here are about -500) and the
    NLP ends on a converged point at the edge."""
    calls = []
    o = maximise(quadratic(fail=lambda c: c[0] < 50.0, calls=calls, base=-500.0), [70.0, 0.9],
                 list(zip(LO, HI)), SCALE, offset=LO, failed_cost=1e3, maxiter=60)
    failed = [c for c, v, ok in o.history if not ok]
    assert failed, "the toy must have tried the failed region"
    assert o.payload is not None and o.value > quadratic(base=-500.0)([70.0, 0.9]).value
    assert o.stopped is None and not o.from_best
    assert 50.0 <= o.chi[0] < 50.01


def test_nlp_budget_stop_returns_the_best_point_not_the_last(monkeypatch):
    now = [0.0]
    monkeypatch.setattr(family_nlp.time, "perf_counter", lambda: now[0])
    values = iter([5.0, 9.0, 7.0, 6.0, 8.0, 4.0])

    def evaluate(chi):
        now[0] += 1.0
        v = next(values)
        return Evaluation(True, v, np.array([1.0, 0.0]), float(chi[0]))

    o = maximise(evaluate, [10.0, 0.5], list(zip(LO, HI)), SCALE, max_wall_s=2.5)
    assert o.stopped == "budget" and o.nit == -1 and o.from_best and "budget" in o.message
    assert o.evaluations == 3 and [v for _, v, _ in o.history] == [5.0, 9.0, 7.0]
    assert o.value == 9.0 and o.chi[0] == o.payload      # the second point, not the third


def test_nlp_best_point_rules():
    # keep="if_not_worse": a start better than anything on the family is kept
    best0 = (np.array([70.0, 0.9]), Evaluation(True, 99.0, None, "start"))
    o = maximise(quadratic(), [70.0, 0.9], list(zip(LO, HI)), SCALE, best0=best0,
                 keep="if_not_worse")
    assert o.from_best and o.payload == "start" and o.value == 99.0
    o = maximise(quadratic(), [70.0, 0.9], list(zip(LO, HI)), SCALE, best0=best0, keep="final")
    assert not o.from_best and o.value == pytest.approx(10.0)
    # everything fails: no point to return
    with pytest.raises(NoConvergedPoint):
        maximise(quadratic(fail=lambda c: True), [70.0, 0.9], list(zip(LO, HI)), SCALE)


def test_nlp_budget_stop_skips_infeasible_points(monkeypatch):
    now = [0.0]
    monkeypatch.setattr(family_nlp.time, "perf_counter", lambda: now[0])
    values, seen = iter([5.0, 9.0, 7.0, 6.0]), []

    def evaluate(chi):
        now[0] += 1.0
        seen.append(np.array(chi))
        return Evaluation(True, next(values), np.array([1.0, 0.0]), len(seen))

    o = maximise(evaluate, [10.0, 0.5], list(zip(LO, HI)), SCALE, max_wall_s=2.5,
                 feasible=lambda c: len(seen) != 2 or not np.array_equal(c, seen[1]))
    assert o.stopped == "budget" and o.value == 7.0 and o.payload == 3
    with pytest.raises(ValueError):
        maximise(quadratic(), [70.0, 0.9], list(zip(LO, HI)), SCALE, keep="best")


def test_nlp_stall_rule_stops_a_creeping_search_with_its_best_point():
    """A family that gains 1e-6 per point after its third: with a stall gain of 1e-4 the NLP
    stops after stall_evaluations such points, returning the best one; without the rule it
    runs on."""
    values = iter([1.0, 2.0, 3.0] + [3.0 + 1e-6 * k for k in range(1, 200)])

    def evaluate(chi):
        return Evaluation(True, next(values), np.array([1.0, 0.0]), float(chi[0]))

    o = maximise(evaluate, [10.0, 0.5], list(zip(LO, HI)), SCALE, stall_gain=1e-4,
                 stall_evaluations=3)
    assert o.stopped == "stalled" and o.from_best and o.nit == -1
    assert o.evaluations == 6 and o.value == pytest.approx(3.0 + 3e-6)
    # failed points count as points without a gain: 2 failures between gains do not stop
    # it, 3 in a row do
    seq = iter([1.0, None, None, 2.0, None, 3.0, None, None, None, 4.0] + [4.0] * 50)

    def failing(chi):
        v = next(seq)
        return Evaluation(False) if v is None else Evaluation(True, v, np.array([1.0, 0.0]))

    o = maximise(failing, [10.0, 0.5], list(zip(LO, HI)), SCALE, stall_gain=1e-4,
                 stall_evaluations=3)
    assert o.stopped == "stalled" and o.value == 3.0 and o.evaluations == 9
    # off: the same creeping family runs to SLSQP's end
    values = iter([1.0, 2.0, 3.0] + [3.0 + 1e-6 * k for k in range(1, 200)])
    o = maximise(evaluate, [10.0, 0.5], list(zip(LO, HI)), SCALE, maxiter=5)
    assert o.stopped != "stalled" and o.evaluations > 6


class _Round:
    def __init__(self, chi, value, stopped):
        self.chi, self.value, self.stopped = np.asarray(chi, float), value, stopped
        self.nfev, self.nit, self.history, self.success = 4, 3, [(chi, value)] * 4, False


def _rounds(run_round, chi0, *, radius, rounds, min_gain, **box):
    """recentred on a toy in scaled chi (value = the round's .value), from value 0 at chi0."""
    return family_nlp.recentred(run_round, _Round(chi0, 0.0, None), scaled=lambda c: c,
                                periodic=np.zeros(len(chi0), bool), radius=radius,
                                rounds=rounds, maxiter=15,
                                gain=lambda r, cur: r.value - cur.value,
                                next_start=lambda r: r, min_gain=min_gain, limit_gain=None,
                                **box)


def test_recentred_restarts_a_stalled_round_while_it_gains():
    """A stalled round inside its box starts a new round while it gained at least min_gain;
    the first stalled round that gains less ends the run."""
    gains = iter([0.5, 0.2, 1e-8, 0.3])
    starts = []

    def run_round(cur, radius, stopped="stalled"):
        starts.append(cur.value)
        return _Round(cur.chi + 0.001, cur.value + next(gains), stopped)

    r = _rounds(run_round, [0.5, 0.5], radius=0.01, rounds=10, min_gain=1e-6)
    assert len(starts) == 3 and r.value == pytest.approx(0.7 + 1e-8)
    assert r.nfev == 12
    # a round that converged inside its box (not stalled) ends the run at once
    starts.clear()
    gains = iter([0.5, 0.2])
    r = _rounds(lambda cur, rad: run_round(cur, rad, stopped=None), [0.5, 0.5], radius=0.01,
                rounds=10, min_gain=1e-6)
    assert len(starts) == 1


def test_recentred_box_grows_on_its_edge_and_shrinks_on_a_stall():
    """A 1-d toy whose round goes to its box edge while chi < 0.1, and stalls (no gain) when
    its box is wider than 0.004: the box doubles up to max_radius, then a stall halves it and
    the run goes on; at min_radius a stall without gain ends it."""
    radii = []

    def run_round(cur, radius):
        radii.append(radius)
        x = float(cur.chi[0])
        if radius > 0.004 + 1e-12 or x >= 0.1:
            return _Round([x], cur.value, "stalled")
        return _Round([x + radius], cur.value + radius, None)

    r = _rounds(run_round, [0.0], radius=0.001, rounds=100, min_gain=1e-9, max_radius=0.008,
                min_radius=0.0005)
    assert radii[:4] == pytest.approx([0.001, 0.002, 0.004, 0.008])
    assert radii[4] == pytest.approx(0.004)          # the stall halved it
    assert r.chi[0] >= 0.1 and radii[-1] == pytest.approx(0.0005)
    assert r.rounds == len(radii)
    # fixed box (no max/min radius): every round at the first radius, a stall ends the run
    radii.clear()
    r = _rounds(run_round, [0.0], radius=0.001, rounds=200, min_gain=1e-9)
    assert set(radii) == {0.001} and r.chi[0] >= 0.1
