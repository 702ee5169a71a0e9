"""Issue 3: structured shooting (switching times as unknowns) and its structure repair."""
import numpy as np
import pytest

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue, solutions
from orbit_opt.equinoctial import families as continuation, fixed_structure as structured

P = catalogue.builtin("paper000-global")
REC = solutions.stored("paper000-global", 1)   # the DE-found extremal (16 s final coast)
CHI = equinoctial_store.chi_of(REC)


@pytest.fixture(scope="module")
def solved():
    sh = structured.StructuredShooting(P, tol=1e-12)
    u0 = structured.structure_from_chi(sh, CHI)
    return sh, u0, sh.solve(u0)


def test_structure_from_stored_extremal(solved):
    sh, u0, _ = solved
    # 4 powered arcs -> 6 switches; the 16 s final coast is dropped (t_f = last burn's end)
    z, tf, sw = sh._split(u0)
    assert len(sw) == 6
    powered_end = [a for a in REC["arcs"] if a["powered"]][-1]["t_end_s"]
    assert tf * sh.tu == pytest.approx(powered_end, abs=1e-3)   # stored at tol 1e-13
    assert np.linalg.norm(sh.residuals(u0)) < 1e-8


def test_structured_solve_agrees_with_event_propagation(solved):
    sh, _, pt = solved
    assert pt.residual_norm <= 1e-12
    assert pt.violation is None
    # the event-based evaluator finds the same switching times and an extremal
    e = pt.evaluation
    assert e.powered_arcs == 4
    assert e.j_mod <= 1e-9
    assert e.x7f == pytest.approx(REC["x7f"], abs=1e-9)
    ev_switches = [a[2] for a in e.arcs[:-1]]
    assert np.allclose(ev_switches[:6], pt.switch_times_s, atol=1e-6)


def test_free_time_thrust_continuation_keeps_extremals(solved):
    _, _, pt = solved
    make = lambda T: structured.StructuredShooting(continuation.with_thrust(P, T), tol=1e-12)  # noqa: E731
    pts, why = structured.continue_structured(make, pt.u, [1000.0, 980.0, 960.0])
    assert why == "reached the end"
    x7f = [q.evaluation.x7f for _, q in pts]
    assert np.all(np.diff(x7f) < 0)                    # less thrust, more gravity loss
    for _, q in pts:
        assert q.residual_norm <= 1e-10 and q.violation is None
        assert q.evaluation.j_mod <= 1e-8              # event-based re-propagation agrees


def test_wrong_sign_switching_function_is_found_and_repaired(solved):
    sh, _, pt = solved
    # end the first burn 200 s late: it then thrusts where S < 0
    z, tf, sw = sh._split(pt.u)
    late = sw.copy()
    late[0] += 200.0 / sh.tu
    merged = sh.pack(z, tf, late)
    assert sh.worst_violation(pt.u) is None
    k, t_s, bad = sh.worst_violation(merged)
    assert bad > 0
    times = np.r_[0.0, late, tf] * sh.tu
    assert times[k] < t_s < times[k + 1]
    repaired = structured.insert_arc(sh, merged, k, t_s)
    _, _, sw_new = sh._split(repaired)
    assert len(sw_new) == len(sw) + 2
    assert np.sum((sw_new * sh.tu > times[k]) & (sw_new * sh.tu < times[k + 1])) == 2


def test_remove_short_arcs():
    sh = structured.StructuredShooting(P, tol=1e-10)
    u = sh.pack(np.r_[np.ones(6) / np.sqrt(6), 0.0], 40.0, np.array([5.0, 5.0 + 1e-5, 20.0, 30.0]))
    assert len(structured.remove_short_arcs(sh, u)) == len(u) - 2
