"""Issue 3: fixed-time shooting, t_f continuation and the fixed-time refinement stage.

The envelope check is physics, not solver output: along a family of extremals
dx7f/dt_f = H / (lambda7_f TU) (H constant on the extremal, lambda7 the mass costate), a
relation the shooting never imposes, so it holds only if every point is a true extremal.
"""
import numpy as np
import pytest

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue, solutions
from orbit_opt.equinoctial import families as continuation
from orbit_opt.equinoctial.refine import Refiner

P = catalogue.builtin("paper000-global")
REC = solutions.stored("paper000-global", 1)   # the DE-found extremal (16 s final coast)
CHI = equinoctial_store.chi_of(REC)


@pytest.fixture(scope="module")
def family():
    sh = continuation.FixedTimeShooting(P, tol=1e-12)
    fam = continuation.trace_tf(sh, CHI, 33000.0, step_s=1000.0)
    return sh, fam


def test_trace_reaches_end_with_converged_points(family):
    _, fam = family
    assert fam.stop_reason == "reached t_f end"
    tfs = [pt.tf_s for pt in fam.points]
    assert tfs[0] == pytest.approx(CHI[7]) and tfs[-1] == pytest.approx(33000.0)
    assert np.all(np.diff(tfs) < 0)
    assert max(pt.residual_norm for pt in fam.points) <= 1e-10
    x7f = [pt.evaluation.x7f for pt in fam.points]
    assert np.all(np.diff(x7f) < 0)                  # a shorter transfer costs more fuel
    assert all(pt.h < 0 for pt in fam.points[1:])    # below the free-time extremal, H < 0


def test_envelope_relation_on_the_family(family):
    sh, fam = family
    mid = fam.points[len(fam.points) // 2]
    a = sh.solve(mid.z, mid.tf_s - 10.0)
    b = sh.solve(mid.z, mid.tf_s + 10.0)
    assert max(a.residual_norm, b.residual_norm) <= 1e-10
    fd = (b.evaluation.x7f - a.evaluation.x7f) / 20.0
    envelope = mid.h / (mid.evaluation.lambda7_f * P.units.tu_s)
    assert fd == pytest.approx(envelope, rel=1e-4)


def test_refiner_final_stages_reach_1e_10():
    chi = CHI.copy()
    chi[7] -= 30.0                     # off the free-time extremal, on its family
    chi[:6] *= 1.0 + 1e-6 * np.arange(1, 7)
    r = Refiner(P).refine(chi, nelder_mead_iterations=0)
    assert r.stages[-1][0] in ("structured", "fixed_time")
    e = r.evaluation
    assert np.max(np.abs(e.residuals)) <= 1e-10
    assert e.x7f == pytest.approx(REC["x7f"], abs=1e-6)
    assert e.powered_arcs == REC["powered_arcs"]


def test_fixed_time_stage_alone_reaches_1e_10():
    chi = CHI.copy()
    chi[7] -= 30.0
    ref = Refiner(P)
    cand, calls = ref.fixed_time_polish(chi)
    e = ref.ev.evaluate(cand)
    assert calls > 0
    assert np.max(np.abs(e.residuals)) <= 1e-10
    assert e.x7f == pytest.approx(REC["x7f"], abs=1e-6)
