"""Issue 3: stored converged solutions re-propagate to their recorded figures.

A regression in the dynamics, events, costs or units changes x7f, t_f, the arc structure or
the residuals of these stored chi and fails here.
"""
import numpy as np
import pytest

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue, solutions
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.propagation.status import Status

# paper 000's records (MEE); paper 001's carry a "dynamics" key and have their own tests
RECORDS = [r for r in solutions.load_all() if r.get("dynamics", "mee_indirect") == "mee_indirect"]


def test_there_are_stored_solutions():
    assert any(r["problem"] == "paper000-global" for r in RECORDS)


@pytest.mark.parametrize("rec", RECORDS, ids=[r["_file"] for r in RECORDS])
def test_stored_solution_reproduces(rec):
    p = catalogue.builtin(rec["problem"])
    ev = TransferEvaluator(p, tol=rec["integration_tolerance"])
    chi = equinoctial_store.chi_of(rec)
    assert np.all(chi >= p.lower) and np.all(chi <= p.upper)
    e = ev.evaluate(chi)
    assert e.status == Status.OK
    assert e.powered_arcs == rec["powered_arcs"]
    assert e.x7f == pytest.approx(rec["x7f"], abs=1e-8)
    assert e.tf_s == pytest.approx(rec["tf_s"], abs=1e-6)
    assert e.lambda7_f < 0                                    # eq. (19)
    stored = np.array([rec["residuals"][n] for n in ev.residual_names])
    assert np.max(np.abs(e.residuals - stored)) <= 1e-9
    assert e.j_mod == pytest.approx(rec["J_mod"], abs=1e-9)
    assert e.j_mod <= 1e-6                                   # an extremal, not a DE point
    assert np.max(np.abs(e.residuals)) <= 1e-10              # issue 3: shooting to 1e-10
    # arc switching times as recorded
    for (pw, a, b), arc in zip(e.arcs, rec["arcs"]):
        assert pw == arc["powered"]
        assert a == pytest.approx(arc["t_start_s"], abs=1e-5)
        assert b == pytest.approx(arc["t_end_s"], abs=1e-5)
