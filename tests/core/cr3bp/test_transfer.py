"""CR3BP low-thrust transfers (paper 001 section 5): thrust system, ACT, stored solutions.

The stored solutions are re-propagated by an independent reference (tests/support/cr3bp_reference.py)
(scipy DOP853 on the CR3BP and the primer-vector law typed out by hand; nothing of
orbit_opt's numerics), and checked against their boundary conditions.
"""
import math

import numpy as np
import pytest

from orbit_opt.cr3bp import EARTH_MOON, ballistic
from orbit_opt.cr3bp.act import act_to_costates, costates_to_act
from orbit_opt.cr3bp.leg import LegSolver, CR3BPRouteOptions
from orbit_opt.cr3bp.nlp import ChiEvaluator
from orbit_opt.cr3bp.problem import (
    CircularToHaloProblem,
    HaloSpec,
    HaloToHaloProblem,
    circular_state,
)
from orbit_opt.propagation import cartesian_integrators as integrators
from orbit_opt.spacecraft import Spacecraft

from cr3bp_reference import (
    MU,
    check_stored,
    ref_jacobi,
    stored,
)

CASES = ("l1halo-l2halo", "circular-l1halo", "gto-l1halo")


# ------------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def l1l2():
    return HaloToHaloProblem()


@pytest.fixture(scope="module")
def leg(l1l2):
    return LegSolver(l1l2.spacecraft, l1l2.constants)


# --------------------------------------------------------------------- thrust system checks

def test_jacobi_conserved_on_coast_of_thrust_system(leg, l1l2):
    """Bang-bang system with rho > 0 throughout (lambda_m0 = 0.9, small lambda_v): a coast;
    the Jacobi constant of the state part must stay put and match the ballistic flow."""
    x0 = l1l2.halo1.state(0.7)
    z = np.array([1e-9, -2e-9, 5e-10, 1e-9, 1e-9, -1e-9, 0.5])
    tg = np.linspace(0.0, 3.0, 31)
    pr = leg.propagate(x0, z, 3.0, "bang_bang", t_grid=tg)
    assert pr.ok and pr.switch_times == [] and pr.initial_throttle == 0.0
    C = np.array([ref_jacobi(y, MU) for y in pr.y_grid])
    assert np.max(np.abs(C - C[0])) < 1e-12
    assert np.allclose(pr.y[:6], ballistic.propagate(x0, 3.0, MU), atol=1e-11)
    assert pr.y[6] == 1.0
    # and with thrust on (rho < 0) the Jacobi constant must change
    pr2 = leg.propagate(x0, np.r_[z[:6] * 3e7, 0.0], 3.0, "bang_bang")
    assert pr2.initial_throttle == 1.0
    assert abs(ref_jacobi(pr2.y, MU) - C[0]) > 1e-4


@pytest.mark.parametrize("law,throttle", [("bang_bang", 0.0), ("bang_bang", 1.0),
                                          ("energy", None)])
def test_costates_are_minus_dH_dx_in_cr3bp(leg, law, throttle):
    """lambda' from the compiled system equals -dH/dx by central differences of H, and
    x' equals dH/dlambda, at a state off the x-y plane (all CR3BP terms active)."""
    rhs = integrators.rhs("cr3bp", law)
    diag = integrators.diagnostics("cr3bp", law)
    pars = leg.propagator(law).pars.copy()
    if throttle is not None:
        pars[4] = throttle
    y = np.array([0.85, 0.05, 0.03, 0.02, 0.15, -0.01, 0.97,
                  0.3, -0.2, 0.1, -0.05, 0.04, 0.02, 0.1])
    f = rhs(y, pars)
    n = 7 if law == "bang_bang" else 6
    for i in range(14):
        if law == "energy" and i in (6, 13):
            continue
        h = 1e-6
        yp, ym = y.copy(), y.copy()
        yp[i] += h
        ym[i] -= h
        dH = (diag(yp, pars)[0] - diag(ym, pars)[0]) / (2 * h)
        if i < 7:       # dH/dx_i = -lambda_i'
            assert f[7 + i] == pytest.approx(-dH, abs=1e-7), i
        else:           # dH/dlambda_i = x_i'
            assert f[i - 7] == pytest.approx(dH, abs=1e-7), i
    assert n in (6, 7)


def test_act_round_trip(l1l2):
    rng = np.random.default_rng(3)
    lo = np.array([-3.0, -10, -1.2, -10, 1e-3, -0.1])
    hi = np.array([3.0, 10, 1.2, 10, 0.1, 0.1])
    for k in range(20):
        s = l1l2.halo1.state(rng.random() * 2.7) if k % 2 else \
            circular_state(0.3, *(rng.random(3) * 3), MU)
        origin = (0, 0, 0) if k % 2 else (-MU, 0, 0)
        a = lo + rng.random(6) * (hi - lo)
        lam = act_to_costates(a, s, MU, origin)
        back = costates_to_act(lam, s, MU, origin)
        assert np.allclose(back, a, rtol=1e-10, atol=1e-12)
        lam2 = act_to_costates(back, s, MU, origin)
        assert np.allclose(lam2, lam, rtol=1e-12, atol=1e-14)
        # the thrust direction is the primer's: alpha = -lambda_v / |lambda_v|
        assert np.linalg.norm(lam[3:6]) == pytest.approx(a[4], rel=1e-12)
    # the ACT rates are those of the costate equation: lambda_r = -lambda_v' - G2^T lambda_v
    s = l1l2.halo1.state(0.3)
    a = np.array([0.2, 0.0, 0.1, 0.0, 0.05, 0.0])   # frozen direction in the frame
    lam = act_to_costates(a, s, MU)
    lv_dot = -lam[0:3] - np.array([-2 * lam[4], 2 * lam[3], 0.0])
    h = 1e-6                                          # d/dt of -Lambda alpha along the flow
    sp = ballistic.propagate(s, h, MU)
    sm = ballistic.propagate(s, -h, MU)
    lvp = act_to_costates(a, sp, MU)[3:6]
    lvm = act_to_costates(a, sm, MU)[3:6]
    assert np.allclose(lv_dot, (lvp - lvm) / (2 * h), atol=1e-8)
    with pytest.raises(ValueError):
        costates_to_act(np.zeros(6), s, MU)


# ------------------------------------------------------------------------ problem validation

def test_problem_validation_names_fields():
    with pytest.raises(ValueError, match="libration_point"):
        HaloSpec("L3", 8000.0)
    with pytest.raises(ValueError, match="az_km"):
        HaloSpec("L1", 0.0)
    with pytest.raises(ValueError, match="az_km"):
        HaloSpec("L1", float("nan"))
    with pytest.raises(ValueError, match="az_km"):
        HaloToHaloProblem(arrival=HaloSpec("L2", 40000.0))      # no L2 halo there
    with pytest.raises(ValueError, match="tof_days"):
        HaloToHaloProblem(tof_days=(35.0, 5.0))
    with pytest.raises(ValueError, match="tau_h2_bounds"):
        HaloToHaloProblem(tau_h2_bounds=(1.0, float("nan")))
    with pytest.raises(ValueError, match="r0_km"):
        CircularToHaloProblem(r0_km=6000.0)
    with pytest.raises(ValueError, match="r0_km"):
        CircularToHaloProblem(r0_km=float("nan"))
    with pytest.raises(ValueError, match="thrust_n"):
        Spacecraft(1000.0, -0.5, 3000.0)
    with pytest.raises(ValueError, match="inc_bounds"):
        CircularToHaloProblem(inc_bounds=(1.0, -1.0))


def test_circular_state_geometry():
    pb = CircularToHaloProblem()
    s = circular_state(pb.r0_lu, 1.0, 0.3, 2.0, MU)
    r = s[:3] - np.array([-MU, 0, 0])
    v_in = s[3:6] + np.array([-r[1], r[0], 0.0])
    assert np.linalg.norm(r) * EARTH_MOON.length_km == pytest.approx(125000.0)
    assert np.dot(r, v_in) == pytest.approx(0.0, abs=1e-15)
    assert np.linalg.norm(v_in) == pytest.approx(math.sqrt((1 - MU) / pb.r0_lu))
    h = np.cross(r, v_in)
    assert math.acos(h[2] / np.linalg.norm(h)) == pytest.approx(0.3)


def test_stored_l1halo_l2halo_meets_boundary_conditions():
    sol, y = check_stored("l1halo-l2halo")
    assert sol["arrival"]["libration_point"] == "L2"
    assert sol["departure"]["libration_point"] == "L1"
    assert 0.99 < sol["m_f_kg"] / 1000.0 < 1.0


def test_stored_circular_l1halo_meets_boundary_conditions():
    check_stored("circular-l1halo")


def test_stored_gto_l1halo_meets_boundary_conditions():
    sol, y = check_stored("gto-l1halo")
    assert sol["departure"]["type"] == "gto" and sol["arrival"]["libration_point"] == "L1"
    assert sol["legs"][-1]["t1"] == pytest.approx(sol["chi"]["tof"], rel=1e-14)
    assert 0.85 < sol["m_f_kg"] / sol["spacecraft"]["m0_kg"] < sol["legs"][0]["x0"][6] / \
        sol["spacecraft"]["m0_kg"]


def test_l1l2_costate_gradient_matches_differences(l1l2):
    sol = stored("l1halo-l2halo")
    chi = np.array([sol["chi"][k] for k in l1l2.chi_names])
    ev = ChiEvaluator(l1l2)
    x0, xf, tof = l1l2.boundary(chi)
    lam0 = np.array(sol["legs"][0]["lambda0"]) / np.r_[[1000.0] * 6, 1.0]
    r = ev.leg.bang_bang(x0, xf, tof, lam0)
    assert r.converged
    g = ev.costate_gradient(chi, r)
    # steps of 1e-7 of the box: the stored point lies within 1e-6 of an arc's birth (the NLP
    # ends at such kinks), where a step of 1e-6 leaves the family on one side
    gf = ev.fd_gradient(chi, r, rel=1e-7)
    assert np.allclose(g, gf, rtol=1e-4, atol=1e-7), (g, gf)


def test_neighbour_problem_converges():
    """A_z = 10 000 km halos (not the paper's 8000 km): the full route from the ACT starts
    (energy -> smoothing from p = 1 -> bang-bang; nothing reused from the stored solution)
    reaches a bang-bang extremal that meets the rendezvous. The test location is the
    paper's printed chi (13.48 d, 0.3451, 1.4874 TU), used as a place, not as a guess."""
    pb = HaloToHaloProblem(departure=HaloSpec("L1", 10000.0), arrival=HaloSpec("L2", 10000.0))
    chi = np.array([pb.constants.days_to_tu(13.48), 0.3451, 1.4874])
    x0, xf, tof = pb.boundary(chi)
    leg = LegSolver(pb.spacecraft, pb.constants)
    r = leg.solve(x0, xf, tof, CR3BPRouteOptions(energy_starts=12), pb.act_origin)
    assert r.converged and r.law == "bang_bang"
    assert r.residual_norm < 1e-10 and abs(r.y_f[13]) < 1e-10
    assert len(r.switch_times) >= 2
    assert 0.97 < r.m_f < 1.0
