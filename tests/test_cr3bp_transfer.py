"""CR3BP low-thrust transfers (paper 001 section 5): thrust system, ACT, stored solutions.

The stored solutions are re-propagated by an independent reference written in this file
(scipy DOP853 on the CR3BP and the primer-vector law typed out by hand; nothing of
orbit_opt's numerics), and checked against their boundary conditions.
"""
import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orbit_opt.cr3bp import EARTH_MOON, ballistic
from orbit_opt.cr3bp.act import act_to_costates, costates_to_act
from orbit_opt.cr3bp.leg import LegSolver, RouteOptions
from orbit_opt.spacecraft import Spacecraft
from orbit_opt.cr3bp.nlp import ChiEvaluator
from orbit_opt.cr3bp.problem import (CircularToHaloProblem,
                                     HaloSpec,
                                     HaloToHaloProblem,
                                     circular_state)
from orbit_opt.cr3bp import store
from orbit_opt.propagation import cartesian_integrators as integrators

MU = EARTH_MOON.mu
CASES = ("l1halo-l2halo", "circular-l1halo", "gto-l1halo")


# --------------------------------------------------------------------- independent reference

def ref_units(sol):
    L, TU = sol["length_unit_km"], sol["time_unit_s"]
    s = sol["spacecraft"]
    T = s["thrust_n"] / (L * 1000.0 / TU ** 2)          # kg L / TU^2
    c = s["isp_s"] * s["g0_m_s2"] / 1000.0 / (L / TU)   # L / TU
    return T, c


def ref_gravity(r, mu):
    x, y, z = r
    d1 = np.array([x + mu, y, z])
    d2 = np.array([x - 1.0 + mu, y, z])
    r1, r2 = np.linalg.norm(d1), np.linalg.norm(d2)
    g = np.array([x, y, 0.0]) - (1 - mu) * d1 / r1 ** 3 - mu * d2 / r2 ** 3
    G = (np.diag([1.0, 1.0, 0.0])
         - (1 - mu) * (np.eye(3) / r1 ** 3 - 3.0 * np.outer(d1, d1) / r1 ** 5)
         - mu * (np.eye(3) / r2 ** 3 - 3.0 * np.outer(d2, d2) / r2 ** 5))
    return g, G


def ref_jacobi(s, mu):
    x, y, z = s[:3]
    r1 = math.sqrt((x + mu) ** 2 + y ** 2 + z ** 2)
    r2 = math.sqrt((x - 1 + mu) ** 2 + y ** 2 + z ** 2)
    return x * x + y * y + 2 * (1 - mu) / r1 + 2 * mu / r2 - float(np.dot(s[3:6], s[3:6]))


def ref_rho(y, c):
    return 1.0 - c * np.linalg.norm(y[10:13]) / y[6] - y[13]


def ref_rhs(t, y, mu, T, c, u):
    r, v, m = y[0:3], y[3:6], y[6]
    lr, lv = y[7:10], y[10:13]
    g, G = ref_gravity(r, mu)
    lvn = np.linalg.norm(lv)
    a = g + np.array([2 * v[1], -2 * v[0], 0.0]) - (T * u / m) * lv / lvn
    dlr = -G.T @ lv
    dlv = -lr - np.array([-2 * lv[1], 2 * lv[0], 0.0])
    return np.concatenate([v, a, [-T * u / c], dlr, dlv, [-T * u * lvn / m ** 2]])


def ref_propagate(sol, max_step=2e-3, leg_index=0):
    """(y(t1), switch times) of one stored leg; events on rho, bounded steps."""
    mu = sol["mu"]
    T, c = ref_units(sol)
    leg = sol["legs"][leg_index]
    y = np.array(leg["x0"] + leg["lambda0"], float)
    t, t1 = leg["t0"], leg["t1"]
    u = 1.0 if ref_rho(y, c) < 0 else 0.0
    switches = []
    while t < t1:
        def ev(tt, yy, *a):
            return ref_rho(yy, c)
        ev.terminal = True
        ev.direction = 1.0 if u == 1.0 else -1.0
        out = solve_ivp(ref_rhs, (t, t1), y, method="DOP853", rtol=1e-12, atol=1e-13,
                        max_step=max_step, events=ev, args=(mu, T, c, u))
        if out.status == 1 and len(out.t_events[0]):
            t, y = float(out.t_events[0][0]), out.y_events[0][0]
            switches.append(t)
            u = 1.0 - u
            continue
        t, y = float(out.t[-1]), out.y[:, -1]
    return y, switches


def ref_propagate_legs(sol, max_step=2e-3):
    """(y(t_end), switch times, worst node mismatch) over all stored legs (one per shooting
    segment): each leg from its own x0, lambda0; the mismatch between a leg's end and the
    next one's start is relative to each component's scale (state 1, costates max |lambda|)."""
    ys, sws, worst = None, [], 0.0
    for k in range(len(sol["legs"])):
        y, sw = ref_propagate(sol, max_step, k)
        sws += sw
        if k + 1 < len(sol["legs"]):
            nxt = sol["legs"][k + 1]
            assert nxt["t0"] == sol["legs"][k]["t1"]
            y1 = np.array(nxt["x0"] + nxt["lambda0"], float)
            scale = np.r_[np.ones(6), y1[6], np.full(7, max(1.0, np.max(np.abs(y1[7:]))))]
            worst = max(worst, float(np.max(np.abs(y - y1) / scale)))
        ys = y
    return ys, sws, worst


def ref_spiral(sol, tau):
    """[r, v, m kg] after tau TU of maximum thrust along the synodic velocity (eq. 42) from
    the stored spiral state0 with the stored m0, by DOP853 on equations typed here."""
    mu = sol["mu"]
    T, c = ref_units(sol)

    def f(t, s):
        v, m = s[3:6], s[6]
        a = ref_gravity(s[:3], mu)[0] + np.array([2 * s[4], -2 * s[3], 0.0]) \
            + (T / m) * v / np.linalg.norm(v)
        return np.concatenate([v, a, [-T / c]])
    sp = sol["spiral"]
    s0 = np.array(sp["state0"] + [sp["m0_kg"]], float)
    out = solve_ivp(f, (0.0, tau), s0, method="DOP853", rtol=1e-13, atol=1e-14)
    return out.y[:, -1]


def ref_halo_state(sol, tau):
    """Arrival halo point: ballistic DOP853 from the stored halo_state0 over tau."""
    a = sol["arrival"]
    tau = tau % a["halo_period"]
    s0 = np.array(a["halo_state0"], float)
    if tau == 0:
        return s0
    out = solve_ivp(lambda t, s: np.concatenate(
        [s[3:6], ref_gravity(s[:3], sol["mu"])[0] + np.array([2 * s[4], -2 * s[3], 0.0])]),
        (0, tau), s0, method="DOP853", rtol=1e-13, atol=1e-14)
    return out.y[:, -1]


def stored(case):
    path = store.solution_path(case)
    if not os.path.exists(path):
        pytest.skip(f"{path} not stored")
    return store.load(case)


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


# ------------------------------------------------------------------------- stored solutions

def _without_kick(sol, dep, r, v_in):
    """(inertial velocity before the departure's kick, unit u, dv [L/TU]): the record's
    dv0_km_s u subtracted, u checked against (alpha0, delta0) in the frame of the velocity
    before the kick (u_t), the radius (u_r) and their normal."""
    u = np.array(dep["dv0_direction"]["unit"])
    dv = dep["dv0_km_s"] * sol["time_unit_s"] / sol["length_unit_km"]
    assert 0 <= dep["dv0_km_s"] <= 5.0 and np.linalg.norm(u) == pytest.approx(1.0)
    v_in = v_in - dv * u
    u_r, u_t = r / np.linalg.norm(r), v_in / np.linalg.norm(v_in)
    a, d = dep["dv0_direction"]["alpha0"], dep["dv0_direction"]["delta0"]
    assert np.allclose(u, math.cos(d) * (math.cos(a) * u_t + math.sin(a) * u_r)
                       + math.sin(d) * np.cross(u_r, u_t), atol=1e-12)
    return v_in, u, dv


def _check_stored(case, pos_tol=1e-7, vel_tol=1e-6):
    """case: a stored solution's name, or a record (store.build_record's dict)."""
    sol = stored(case) if isinstance(case, str) else case
    assert sol["dynamics"] == "cr3bp"
    assert sol["mu"] == pytest.approx(MU, abs=0)
    leg = sol["legs"][0]
    m0 = sol["spacecraft"]["m0_kg"]
    # departure on its orbit
    dep = sol["departure"]
    x0 = np.array(leg["x0"][:6])
    if dep["type"] == "gto":
        # the GTO perigee: radius R_E + h_p from the Earth, in the Earth-Moon plane at angle
        # omega from the x axis, inertial velocity normal to it with the GTO's vis-viva speed
        mu, L = sol["mu"], sol["length_unit_km"]
        s0 = np.array(dep["state"], float)
        r = s0[:3] - np.array([-mu, 0, 0])
        v_in = s0[3:6] + np.array([-r[1], r[0], 0.0])
        if "dv0_km_s" in dep:
            # initial kick at the perigee (sections 5.4.1-5.4.2): the spiral starts from the
            # perigee state + dv0 u; the geometry below is the one of the state before it
            v_in, u, dv = _without_kick(sol, dep, r, v_in)
            before = np.array(dep["gto_perigee_state"], float)
            assert np.allclose(before[:3], s0[:3], rtol=0, atol=0)
            assert np.allclose(before[3:6], s0[3:6] - dv * u, rtol=0, atol=1e-14)
            assert abs(v_in[2]) < 1e-15
            v_in[2] = 0.0
        rp = (dep["r_earth_km"] + dep["perigee_altitude_km"]) / L
        ra = dep["apogee_radius_km"] / L
        assert dep["perigee_altitude_km"] > 0
        assert np.linalg.norm(r) == pytest.approx(rp, rel=1e-13)
        assert r[2] == 0.0 and v_in[2] == 0.0 and np.dot(r, v_in) == pytest.approx(0, abs=1e-14)
        assert math.atan2(r[1], r[0]) % (2 * math.pi) == pytest.approx(dep["omega"], abs=1e-12)
        assert np.linalg.norm(v_in) ** 2 == pytest.approx(
            (1 - mu) * (2 / rp - 2 / (rp + ra)), rel=1e-13)
        assert np.cross(r, v_in)[2] > 0                           # prograde
        # the spiral: from that perigee with m0, maximum thrust along v, to the leg's start
        sp = sol["spiral"]
        assert np.array_equal(sp["state0"], dep["state"]) and sp["m0_kg"] == m0
        T, c = ref_units(sol)
        assert leg["x0"][6] == pytest.approx(m0 - T / c * sp["duration"], rel=1e-12)
        s_end = ref_spiral(sol, sp["duration"])
        assert np.max(np.abs(s_end[:6] - x0)) < 1e-8, s_end[:6] - x0
        assert s_end[6] == pytest.approx(leg["x0"][6], rel=1e-12)
    else:
        assert leg["x0"][6] == m0
        assert np.allclose(x0, dep["state"], atol=1e-14)
    if dep["type"] == "halo":
        hs = dict(sol, arrival=dep)
        assert np.allclose(ref_halo_state(hs, dep["tau_h"]), x0, atol=1e-9)
    elif dep["type"] == "circular":
        r = x0[:3] - np.array([-sol["mu"], 0, 0])
        v_in = x0[3:6] + np.array([-r[1], r[0], 0.0])
        if "dv0_km_s" in dep:
            # initial kick (section 5.4.1): x0's velocity = circular velocity + dv0 u
            v_in = _without_kick(sol, dep, r, v_in)[0]
        assert np.linalg.norm(r) * sol["length_unit_km"] == pytest.approx(dep["r0_km"],
                                                                           rel=1e-12)
        assert np.dot(r, v_in) == pytest.approx(0.0, abs=1e-13)
        assert np.linalg.norm(v_in) ** 2 * np.linalg.norm(r) == pytest.approx(
            1 - sol["mu"], rel=1e-12)
    y, sw, node_gap = ref_propagate_legs(sol)
    assert node_gap < 1e-8, node_gap                           # shooting segments join up
    arr = sol["arrival"]
    xf = ref_halo_state(sol, arr["tau_h"])
    assert np.max(np.abs(y[0:3] - xf[0:3])) < pos_tol, y[0:3] - xf[0:3]
    assert np.max(np.abs(y[3:6] - xf[3:6])) < vel_tol, y[3:6] - xf[3:6]
    assert abs(y[13]) < 1e-7                                 # lambda_m(tf) = 0
    assert y[6] == pytest.approx(sol["m_f_kg"], abs=1e-6)    # m_f
    assert len(sw) == len(sol["switch_times"])
    assert np.allclose(sw, sol["switch_times"], atol=1e-6)
    return sol, y


def test_stored_l1halo_l2halo_meets_boundary_conditions():
    sol, y = _check_stored("l1halo-l2halo")
    assert sol["arrival"]["libration_point"] == "L2"
    assert sol["departure"]["libration_point"] == "L1"
    assert 0.99 < sol["m_f_kg"] / 1000.0 < 1.0


def test_stored_circular_l1halo_meets_boundary_conditions():
    _check_stored("circular-l1halo")


def test_stored_gto_l1halo_meets_boundary_conditions():
    sol, y = _check_stored("gto-l1halo")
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
    gf = ev.fd_gradient(chi, r, rel=1e-6)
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
    r = leg.solve(x0, xf, tof, RouteOptions(energy_starts=12), pb.act_origin)
    assert r.converged and r.law == "bang_bang"
    assert r.residual_norm < 1e-10 and abs(r.y_f[13]) < 1e-10
    assert len(r.switch_times) >= 2
    assert 0.97 < r.m_f < 1.0
