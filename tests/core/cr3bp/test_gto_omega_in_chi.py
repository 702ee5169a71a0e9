"""The GTO orientation in chi (GtoToHaloProblem omega_in_chi = True): chi = (TOF, tau_s, tau_h
[, kick], omega), omega periodic over [0, 2 pi]; d x0 / d omega by central differences of the
spiral propagation; records carry chi's omega and pass the independent check."""
import dataclasses
import math

import numpy as np
import pytest
from cr3bp_reference import problem_of, stored_gto, z_of

from orbit_opt.cr3bp import store
from orbit_opt.cr3bp.definition import from_definition, to_definition
from orbit_opt.cr3bp.gto import GtoToHaloProblem
from orbit_opt.cr3bp.nlp import ChiEvaluator, Point
from orbit_opt.cr3bp.resume import gto_problem
from orbit_opt.verify.cr3bp import check_record


@pytest.fixture(scope="module")
def lifted():
    """The stored solution lifted to the omega-in-chi mode at its own omega, the bang-bang
    re-solved from its costates."""
    rec = stored_gto()
    base = problem_of(rec)
    po = dataclasses.replace(base, omega=None, omega_in_chi=True)
    chi = np.r_[[rec["chi"][k] for k in base.chi_names], base.omega_value]
    r = po.leg_solver().bang_bang(*po.boundary(chi), z_of(rec))
    assert r.converged
    return rec, base, po, chi, r


def test_the_mode_appends_a_periodic_omega(lifted):
    rec, base, po, chi, r = lifted
    assert "omega_in_chi" not in to_definition(base) and "omega_in_chi" not in base.spec()
    assert po.chi_names == ("tof", "tau_s", "tau_h", "omega")
    assert np.array_equal(po.lower()[:3], base.lower())
    assert list(po.lower()[3:]) == [0.0] and list(po.upper()[3:]) == [2 * math.pi]
    assert po.periods()[3] == 2 * math.pi and math.isnan(po.periods()[1])
    narrow = dataclasses.replace(po, omega_bounds=(1.0, 2.0))
    assert math.isnan(narrow.periods()[3])          # a narrower box is not periodic
    with pytest.raises(ValueError, match="omega_of"):
        po.omega_value


def test_same_omega_same_boundary_and_m_f(lifted):
    rec, base, po, chi, r = lifted
    x0, xf, tof = po.boundary(chi)
    b0, bf, bt = base.boundary(chi[:3])
    assert np.max(np.abs(x0 - b0)) < 1e-12 and np.array_equal(xf, bf) and tof == bt
    assert r.m_f * 1000.0 == pytest.approx(rec["m_f_kg"], abs=1e-6)
    # omega and omega + 2 pi are one departure
    assert np.max(np.abs(po.boundary(np.r_[chi[:3], chi[3] + 2 * math.pi])[0] - x0)) < 1e-9


def test_omega_column_and_gradient_match_differences(lifted):
    rec, base, po, chi, r = lifted
    d0, df, dt = po.boundary_jacobian(chi)
    assert d0.shape == (7, 4) and d0[6, 3] == 0.0 and not df[:, 3].any() and dt[3] == 0.0
    h = 3e-7
    cp, cm = chi.copy(), chi.copy()
    cp[3] += h
    cm[3] -= h
    fd = (po.boundary(cp)[0] - po.boundary(cm)[0]) / (2 * h)
    # the spiral's end is a Taylor integration to 1e-15 tolerance: differences of it in omega
    # agree to ~2e-4 relative for steps of 3e-8 to 1e-5 rad (measured)
    assert np.allclose(d0[:6, 3], fd[:6], rtol=1e-3, atol=1e-6)
    # the other columns are the fixed-omega problem's
    b0 = base.boundary_jacobian(chi[:3])[0]
    assert np.allclose(d0[:, :3], b0, rtol=1e-9, atol=1e-12)
    g = ChiEvaluator(po, leg=po.leg_solver()).costate_gradient(chi, r)
    leg = po.leg_solver()
    hm = 1e-6
    cp[3], cm[3] = chi[3] + hm, chi[3] - hm
    dm = (leg.bang_bang(*po.boundary(cp), r.z).m_f -
          leg.bang_bang(*po.boundary(cm), r.z).m_f) / (2 * hm)
    # kg/rad; at the step (1) omega the same transfer's slope was -10.8 kg/rad
    assert g[3] * 1000.0 == pytest.approx(dm * 1000.0, abs=2e-3)
    if rec["departure"].get("omega_in_chi"):
        assert abs(g[3] * 1000.0) < 1.0      # the NLP's optimum is stationary in omega


def test_record_carries_chi_omega_and_passes_the_check(lifted):
    rec, base, po, chi, r = lifted
    moved = chi.copy()
    moved[3] -= 1e-4
    r2 = ChiEvaluator(po, leg=po.leg_solver()).track(moved, Point(chi, r))
    assert r2.converged
    d = store.build_record(po, moved, r2)
    assert d["departure"]["omega"] == float(moved[3]) and d["departure"]["omega_in_chi"]
    assert d["problem"]["omega_in_chi"] and d["problem"]["omega"] is None
    assert check_record(d) == []
    back = gto_problem(d)
    assert back.omega_in_chi and back.chi_names == po.chi_names
    # a record whose omega does not match its departure state fails the check
    bad = dict(d, departure=dict(d["departure"], omega=float(moved[3]) + 0.01))
    assert check_record(bad)


def _def(**top):
    d = to_definition(GtoToHaloProblem(omega_in_chi=True))
    d.update(top)
    return d


def test_definition_round_trip_and_conflicts():
    p = from_definition(_def())
    assert p.omega_in_chi and p.omega is None and from_definition(to_definition(p)) == p
    d = _def()
    d["departure"]["omega"] = 1.0
    with pytest.raises(ValueError) as e:
        from_definition(d)
    assert str(e.value).startswith("departure.omega"), str(e.value)
    with pytest.raises(ValueError) as e:
        from_definition(_def(dv0_bounds_km_s=[0.0, 0.1]))
    assert str(e.value).startswith("omega_in_chi"), str(e.value)
    with pytest.raises(ValueError) as e:
        from_definition(_def(omega_bounds=[2.0, 1.0]))
    assert str(e.value).startswith("omega_bounds"), str(e.value)
    # with the kick in chi, omega comes last
    k = from_definition(_def(dv0_bounds_km_s=[0.0, 0.1], dv0_in_chi=True))
    assert k.chi_names[-1] == "omega" and k.chi_names[3] == "dv0_km_s"
    from orbit_opt import catalogue
    pb = catalogue.builtin("paper001-gto-l1halo").with_overrides(["definition.omega_in_chi=true"])
    assert pb.transfer.chi_names[-1] == "omega"
