"""SIMD batch propagation (propagate_batch) against the scalar propagator and evaluator."""
import numpy as np
import pytest

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import solutions
from orbit_opt.catalogue import builtin
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.propagation.status import Status
from orbit_opt.equinoctial.batch_cost import BatchEvaluator

TOL = 1e-10


@pytest.fixture(scope="module")
def evaluator():
    return TransferEvaluator(builtin("paper000-global"), tol=TOL)


def _random_rows(p, n=20, seed=11):
    rng = np.random.default_rng(seed)
    return rng.uniform(p.lower, p.upper, size=(n, 8))


def _near_rows(p, n=4, seed=12):
    base = equinoctial_store.chi_of(solutions.stored("paper000-global"))
    rng = np.random.default_rng(seed)
    width = np.array(p.upper) - np.array(p.lower)
    rows = np.clip(base + 1e-5 * width * rng.standard_normal((n, 8)), p.lower, p.upper)
    return np.vstack([base, rows])


def _ulp_sensitive(ev, row, a):
    for r in (np.nextafter(row, np.inf), np.nextafter(row, -np.inf)):
        e = ev.prop.propagate(ev.initial_state(r), ev.tf_canonical(r))
        if (e.status, len(e.arcs)) != (a.status, len(a.arcs)):
            return True
    return False


@pytest.mark.parametrize("stop_event", [False, True])
def test_random_rows_agree_with_scalar(evaluator, stop_event):
    p = evaluator.problem
    rows = _random_rows(p)
    be = BatchEvaluator(evaluator, stop_event=stop_event)
    _, rb = be.propagate_rows(rows)
    statuses = set()
    for k, row in enumerate(rows):
        a = evaluator.prop.propagate(evaluator.initial_state(row), evaluator.tf_canonical(row))
        b = rb[k]
        statuses.add(a.status)
        if (b.status, len(b.arcs)) != (a.status, len(a.arcs)):
            # Allowed only where the scalar evaluator itself is that ill-conditioned: a
            # near-tangent switch that one ulp of chi already adds or removes (seed 11 row 17:
            # 23 arcs, 25 at chi +- 1 ulp; batch gives 25).
            assert _ulp_sensitive(evaluator, row, a), k
            continue
        assert [x.powered for x in b.arcs] == [x.powered for x in a.arcs]
        assert abs(b.t - a.t) <= 1e-12 * max(1.0, a.t)
        for x, y in zip(a.arcs, b.arcs):
            assert abs(x.t_start - y.t_start) <= 1e-9 and abs(x.t_end - y.t_end) <= 1e-9
        assert np.max(np.abs(b.y - a.y) / (1.0 + np.abs(a.y))) <= 1e-10, k
    assert Status.OK in statuses and len(statuses) >= 2   # the rows exercise the guards too
    Js, Rs, Ss = evaluator.batch_scalar(rows)
    Jb, Rb, Sb = be.batch(rows)
    assert np.array_equal(Ss, Sb)
    ok = Ss == 0
    assert np.max(np.abs(Jb[ok] - Js[ok]) / np.abs(Js[ok])) <= 1e-8
    assert np.array_equal(Jb[~ok], Js[~ok])
    np.testing.assert_allclose(Rb[ok], Rs[ok], rtol=1e-8, atol=1e-13)


def test_near_optimal_rows_agree_with_scalar(evaluator):
    p = evaluator.problem
    rows = _near_rows(p)
    be = BatchEvaluator(evaluator, stop_event=True)
    Js, _, Ss = evaluator.batch_scalar(rows)
    Jb, _, Sb = be.batch(rows)
    assert np.array_equal(Ss, Sb)
    assert Ss[0] == 0 and Js[0] < 1e-6     # the stored solution converges at the DE tolerance
    ok = Ss == 0
    # J_mod here is ~1e-8..1e-3; the two agree far below the integration error (tol 1e-10)
    assert np.max(np.abs(Jb[ok] - Js[ok])) <= 1e-10
    assert np.max(np.abs(Jb[ok] - Js[ok]) / np.abs(Js[ok])) <= 1e-2
    _, rb = be.propagate_rows(rows)
    for k, row in enumerate(rows):
        a = evaluator.evaluate(row)
        assert len(rb[k].arcs) == len(a.arcs)


def test_invalid_rows_and_lane_drain(evaluator):
    p = evaluator.problem
    rows = _random_rows(p, n=6, seed=5)
    rows[2, 3] = np.nan
    rows[4, 7] = -1.0      # t_f <= 0
    be = BatchEvaluator(evaluator, batch_size=4)
    Js, Rs, Ss = evaluator.batch_scalar(rows)
    Jb, Rb, Sb = be.batch(rows)
    assert np.array_equal(Ss, Sb) and Sb[2] == Status.INVALID_INPUT
    assert Sb[4] == Status.INVALID_INPUT
    np.testing.assert_allclose(Jb, Js, rtol=1e-8)
    # fewer rows than lanes, and one row alone
    for sub in (rows[:3], rows[:1]):
        J1, _, S1 = be.batch(sub)
        np.testing.assert_allclose(J1, Js[:len(sub)], rtol=1e-8)
        assert np.array_equal(S1, Ss[:len(sub)])
    assert be.batch(np.empty((0, 8)))[0].shape == (0,)


def test_rows_independent_of_lane_grouping(evaluator):
    """Like TransferEvaluator.batch: a row's result does not depend on its neighbours."""
    p = evaluator.problem
    rows = _random_rows(p, n=24, seed=21)
    be = BatchEvaluator(evaluator)
    J1, R1, S1 = be.batch(rows)
    perm = np.random.default_rng(2).permutation(len(rows))
    J2, R2, S2 = be.batch(rows[perm])
    J3 = np.concatenate([be.batch(rows[i:i + 5])[0] for i in range(0, len(rows), 5)])
    assert np.array_equal(J1[perm], J2) and np.array_equal(S1[perm], S2)
    assert np.array_equal(np.isnan(R1[perm]), np.isnan(R2))
    assert np.array_equal(np.nan_to_num(R1[perm]), np.nan_to_num(R2))
    assert np.array_equal(J1, J3)


@pytest.mark.parametrize("stop_event", [False, True])
def test_step_and_switch_budgets_like_scalar(stop_event):
    from orbit_opt.propagation.equinoctial import GuardSettings, MEEPropagator
    from orbit_opt.propagation.equinoctial_batch import MEEBatchPropagator
    p = builtin("paper000-global")
    ev = TransferEvaluator(p, tol=TOL)
    guards = GuardSettings(max_steps=120, max_switches=3)
    sp = MEEPropagator(p.u_max, p.c, TOL, guards)
    bp = MEEBatchPropagator(p.u_max, p.c, TOL, guards, stop_event=stop_event)
    rows = _random_rows(p, n=40, seed=31)
    y0s = np.array([ev.initial_state(r) for r in rows])
    tfs = np.array([ev.tf_canonical(r) for r in rows])
    rb = bp.propagate_many(y0s, tfs)
    seen = set()
    for k in range(len(rows)):
        a = sp.propagate(y0s[k], tfs[k])
        seen.add(a.status)
        assert rb[k].status == a.status, k
        assert len(rb[k].arcs) == len(a.arcs), k
        if a.status == Status.STEP_BUDGET:
            assert rb[k].steps == a.steps
        assert np.max(np.abs(rb[k].y - a.y) / (1.0 + np.abs(a.y))) <= 1e-10, k
    assert {Status.STEP_BUDGET, Status.TOO_MANY_SWITCHES} <= seen
