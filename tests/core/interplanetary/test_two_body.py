"""Paper 001, two-body part: dynamics, ephemeris, the route, the stored Earth-Mars optimum."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orbit_opt.dynamics import cartesian
from orbit_opt.ephemeris import EpochOutOfRange, de421, planet_state, small_bodies
from orbit_opt.interplanetary import ProblemError, earth_mars
from orbit_opt.interplanetary import store as solution_io
from orbit_opt.interplanetary.free_epoch import EpochEvaluator, epoch_gradient
from orbit_opt.interplanetary.leg_route import (
    TwoBodyRouteOptions,
    energy_mass,
    energy_solve,
    solve_leg,
)
from orbit_opt.propagation import cartesian_integrators as integrators
from orbit_opt.propagation.cartesian import LegPropagator

from two_body_reference import propagate_leg

AU = de421.ephemeris().au_km


@pytest.fixture(scope="module")
def paper_fuel_route():
    pb = earth_mars()
    t0, t1 = 4260.62, 4735.1
    return pb, t0, t1 - t0, solve_leg(pb.leg_problem(t0, t1 - t0))


# --- dynamics -------------------------------------------------------------------------------

@pytest.mark.parametrize("gravity,law", [("two_body", "bang_bang"), ("two_body", "fuel_exp"),
                                         ("two_body", "fuel_atan"), ("two_body", "energy"),
                                         ("cr3bp", "bang_bang")])
def test_costates_are_minus_dH_dx(gravity, law):
    """lambda' = -dH/dx (at fixed u: the smoothed laws replace only the control)."""
    rng = np.random.default_rng(1)
    y = np.concatenate([rng.normal(size=6) + [1.0, 0.2, 0.1, 0.0, 1.0, 0.0], [0.9],
                        rng.normal(size=6) * 0.5, [0.3]])
    pars = np.array([0.012 if gravity == "cr3bp" else 1.0, 0.04, 1.25, 8.0, 1.0])
    f = integrators.rhs(gravity, law)(y, pars)
    H = integrators.diagnostics(gravity, law)
    u = H(y, pars)[2]
    # fixed-u Hamiltonian: for smoothed laws evaluate the bang-bang H with throttle = u
    Hfix = integrators.diagnostics(gravity, "bang_bang") if law.startswith("fuel") else H
    pfix = pars.copy()
    pfix[cartesian.PAR_THROTTLE] = u
    for i in range(7):
        h = 1e-6
        yp, ym = y.copy(), y.copy()
        yp[i] += h
        ym[i] -= h
        dH = (Hfix(yp, pfix)[0] - Hfix(ym, pfix)[0]) / (2 * h)
        assert f[7 + i] == pytest.approx(-dH, rel=1e-6, abs=1e-8), i
        # and x' = dH/dlambda
        yp, ym = y.copy(), y.copy()
        yp[7 + i] += h
        ym[7 + i] -= h
        if law.startswith("energy") and i == 6:
            continue   # lambda_m is not part of the energy problem
        dHl = (Hfix(yp, pfix)[0] - Hfix(ym, pfix)[0]) / (2 * h)
        assert f[i] == pytest.approx(dHl, rel=1e-6, abs=1e-8), i


def test_unknown_law_and_gravity_are_rejected():
    with pytest.raises(ValueError, match="law"):
        cartesian.build_system("two_body", "quadratic")
    with pytest.raises(ValueError, match="gravity"):
        cartesian.build_system("j2", "bang_bang")


# --- ephemeris ------------------------------------------------------------------------------

def test_de421_earth_against_astronomical_almanac():
    """Astronomical Almanac 1999 p. C20 (quoted in the IDL astrolib XYZ docs): geometric
    geocentric Sun, J2000 equator, JD 2451200.5 TT = (0.51453130, -0.7697110, -0.3337152) AU;
    the Almanac prints 1e-7 AU (15 km)."""
    r, v, a = planet_state("earth", 2451200.5 - 2451544.5)
    aa = np.array([0.51453130, -0.7697110, -0.3337152])
    assert np.linalg.norm(-r / AU - aa) * AU < 30.0


def test_de421_venus_against_horizons():
    """JPL Horizons (DE406) Venus w.r.t. the SSB, J2000 ecliptic, JD 2440210.5:
    (6.760082873889577E-01, 2.703844509385927E-01, -3.516131848906173E-02) AU and
    (-7.625856605351397E-03, 1.867670219630771E-02, 6.939357710100474E-04) AU/d."""
    r, v, _ = planet_state("venus", 2440210.5 - 2451544.5, center="ssb")
    Q = small_bodies.ecliptic_to_icrf(84381.448).T       # ICRF -> ecliptic
    ref_r = np.array([6.760082873889577E-01, 2.703844509385927E-01, -3.516131848906173E-02])
    ref_v = np.array([-7.625856605351397E-03, 1.867670219630771E-02, 6.939357710100474E-04])
    assert np.linalg.norm(Q @ r / AU - ref_r) * AU < 10.0          # km (DE406 vs DE421)
    assert np.linalg.norm(Q @ v * 86400 / AU - ref_v) * AU / 86400 < 1e-5   # km/s


def test_de421_acceleration_and_mu():
    assert de421.ephemeris().mu_sun_km3_s2() == pytest.approx(132712440040.9446, rel=1e-13)
    t, h = 4265.75, 1e-3
    r, v, a = planet_state("mars", t)
    vp, vm = planet_state("mars", t + h)[1], planet_state("mars", t - h)[1]
    assert np.allclose(a, (vp - vm) / (2 * h * 86400), rtol=1e-6)
    # Mars's heliocentric acceleration is Keplerian to ~1e-4 (planetary perturbations)
    kep = -de421.MU_SUN_KM3_S2 * r / np.linalg.norm(r) ** 3
    assert np.linalg.norm(a - kep) < 1e-3 * np.linalg.norm(kep)


@pytest.mark.parametrize("t", [-40000.0, 80000.0])
def test_epoch_outside_span_raises(t):
    with pytest.raises(EpochOutOfRange, match=rf"{t}.*MJD2000.*span"):
        planet_state("earth", t)
    with pytest.raises(ValueError):
        planet_state("mars", t)


def test_apophis_elements_reproduce_horizons_cartesian():
    ent = small_bodies._entry("apophis")
    r, v, _ = small_bodies.state("apophis", ent["elements"]["epoch_jd_tdb"] - 2451544.5)
    ref = np.array(ent["check_icrf_state_au_au_d"])
    assert np.linalg.norm(r / small_bodies.AU_KM - ref[:3]) < 1e-10
    assert np.linalg.norm(v * 86400 / small_bodies.AU_KM - ref[3:]) < 1e-12


def _without_elements(monkeypatch, name):
    """The catalogue with `name`'s elements removed (as for a body with no citable source)."""
    import copy
    cat = copy.deepcopy(small_bodies.catalogue())
    for k in cat["bodies"]:
        if k.lower() == name.lower():
            cat["bodies"][k]["elements"] = None
    monkeypatch.setattr(small_bodies, "catalogue", lambda: cat)


def test_small_body_errors_name_the_cause(monkeypatch):
    with pytest.raises(KeyError, match="not in small_bodies.json"):
        small_bodies.state("2099 XX", 6500.0)
    for t in (6500.0 + 200 * 365.25, -60000.0, float("nan")):
        with pytest.raises(EpochOutOfRange, match="element epoch"):
            small_bodies.state("1991 VG", t)
    _without_elements(monkeypatch, "2000 SG344")
    with pytest.raises(ValueError, match="no elements"):
        small_bodies.state("2000 SG344", 7000.0)


# GTOC5 data rows (beam_paco__gtoc5 gtoc5/ast_ephem.txt): a AU, e, i, w, Node, M deg at MJD 55400
GTOC5_ROWS = {"1991 VG": (1.02693105, 0.049102342, 1.4455576, 24.5471836, 73.9758496, 302.5055011),
              "2000 SG344": (0.97743978, 0.066825678, 0.1107731, 275.1659472, 192.1278015,
                             324.2415045),
              "2001 GP2": (1.03771366, 0.073929667, 1.2795131, 111.2781155, 196.8610563,
                           181.7782831)}


@pytest.mark.parametrize("name", sorted(GTOC5_ROWS))
def test_gtoc3_asteroid_elements_give_the_hand_computed_state(name):
    """At the element epoch (MJD 55400 = MJD2000 3856) the state is the textbook conversion
    (P, Q vectors; Kepler's equation by bisection) in the GTOC5 AU and mu, rotated to ICRF."""
    a_au, e, i, w, node, M = GTOC5_ROWS[name]
    el = small_bodies._entry(name)["elements"]
    assert (el["a_au"], el["e"], el["i_deg"], el["argp_deg"], el["raan_deg"],
            el["mean_anomaly_deg"]) == (a_au, e, i, w, node, M)
    assert el["epoch_jd_tdb"] - 2451544.5 == 3856.0                 # MJD 55400 - 51544
    au, mu = 1.49597870691e8, 1.32712440018e11                     # GTOC5 constants
    lo, hi = 0.0, 2 * math.pi
    Mr = math.radians(M)
    for _ in range(200):                                            # E - e sin E = M
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid - e * math.sin(mid) < Mr else (lo, mid)
    E = 0.5 * (lo + hi)
    a = a_au * au
    ir, wr, Or = (math.radians(x) for x in (i, w, node))
    P = np.array([math.cos(wr) * math.cos(Or) - math.sin(wr) * math.sin(Or) * math.cos(ir),
                  math.cos(wr) * math.sin(Or) + math.sin(wr) * math.cos(Or) * math.cos(ir),
                  math.sin(wr) * math.sin(ir)])
    Q = np.array([-math.sin(wr) * math.cos(Or) - math.cos(wr) * math.sin(Or) * math.cos(ir),
                  -math.sin(wr) * math.sin(Or) + math.cos(wr) * math.cos(Or) * math.cos(ir),
                  math.cos(wr) * math.sin(ir)])
    n = math.sqrt(mu / a ** 3)
    r_ecl = a * (math.cos(E) - e) * P + a * math.sqrt(1 - e * e) * math.sin(E) * Q
    v_ecl = (a * n / (1 - e * math.cos(E))) * (-math.sin(E) * P + math.sqrt(1 - e * e) * math.cos(E) * Q)
    eps = math.radians(84381.448 / 3600.0)                          # IAU 1976 obliquity
    rot = np.array([[1, 0, 0], [0, math.cos(eps), -math.sin(eps)], [0, math.sin(eps), math.cos(eps)]])
    r, v, acc = small_bodies.state(name, 3856.0)
    assert np.linalg.norm(r - rot @ r_ecl) < 1e-3                   # km
    assert np.linalg.norm(v - rot @ v_ecl) < 1e-9                   # km/s
    assert np.allclose(acc, -mu * r / np.linalg.norm(r) ** 3, rtol=1e-12)
    # one period later the orbit closes (two-body with the same mu)
    T_days = 2 * math.pi / n / 86400.0
    r2, v2, _ = small_bodies.state(name, 3856.0 + T_days)
    assert np.linalg.norm(r2 - r) < 1e-2 and np.linalg.norm(v2 - v) < 1e-8


# --- problem data ---------------------------------------------------------------------------

def test_problem_validation_names_the_field():
    pb = earth_mars()
    with pytest.raises(ProblemError, match="thrust_n"):
        pb.with_spacecraft(thrust_n=-1.0)
    from dataclasses import replace
    with pytest.raises(ProblemError, match="tof_bounds_days"):
        replace(pb, tof_bounds_days=((500.0, 200.0),))
    with pytest.raises(ProblemError, match="nodes\\[0\\].type"):
        replace(pb, nodes=tuple(reversed(pb.nodes)))


# --- route ----------------------------------------------------------------------------------

def test_energy_optimal_earth_mars_at_paper_epochs():
    """Paper 001 section 4.1: 4265.75 -> 4719.02 MJD2000 from zero costates, m_f 1287 kg."""
    lp = earth_mars().leg_problem(4265.75, 4719.02 - 4265.75)
    e = energy_solve(lp)
    assert e.converged
    assert energy_mass(lp, e.z) == pytest.approx(1287.3, abs=0.5)


def test_continuation_tends_to_bang_bang(paper_fuel_route):
    """Fig. 3: the throttle approaches bang-bang and m_f changes monotonically with p."""
    _, _, _, sol = paper_fuel_route
    assert sol.converged and sol.law == "bang_bang"
    smooth = [s for s in sol.stages if s.stage == "smooth"]
    assert [s.p for s in smooth] == [2.0 ** k for k in range(1, 11)]
    mf = np.array([s.m_f_kg for s in smooth])
    assert np.all(np.diff(mf) > 0)
    # mean distance of u from {0, 1}: 0.28 at p = 2, 0.04 at p = 1024 (a near-singular
    # stretch with rho ~ 0 keeps it from vanishing faster, see docs/model-facts.md#continuation-traps)
    grey = np.array([np.mean(np.minimum(s.u, 1.0 - s.u)) for s in smooth])
    assert np.all(np.diff(grey) < 0)
    assert grey[-1] < 0.06 and grey[-1] < grey[0] / 4
    assert sol.m_f_kg >= mf[-1] - 0.05       # bang-bang next to the highest p
    assert 1290.0 < sol.m_f_kg < 1300.0      # paper at its (non-stationary) epochs: 1295.04


def test_h_constant_on_coast_arc(paper_fuel_route):
    pb, t0, tof, sol = paper_fuel_route
    lp = pb.leg_problem(t0, tof)
    sc = lp.scaling
    prop = LegPropagator("two_body", "bang_bang", 1e-13, 1.0, sc.thrust(lp.thrust_n),
                         sc.exhaust_speed(lp.isp_s, lp.g0_m_s2))
    y0 = np.concatenate([sc.state_to_internal(sol.x0), sc.costate_to_internal(sol.lambda0)])
    sw = np.array(sol.switch_times_s) / sc.tu_s
    # the longest coast: between switches where the throttle is 0
    arcs = list(zip(np.concatenate([[0.0], sw]), np.concatenate([sw, [tof * 86400 / sc.tu_s]])))
    pr = prop.propagate(y0, tof * 86400 / sc.tu_s, t_grid=np.linspace(0, tof * 86400 / sc.tu_s, 400))
    coast = pr.u_grid == 0.0
    assert coast.sum() > 50
    H = np.array([prop.diagnostics(y, throttle=0.0)[0] for y in pr.y_grid[coast]])
    assert np.ptp(H) < 1e-10 * max(1.0, np.max(np.abs(H)))
    assert len(arcs) == len(sw) + 1


def test_free_epoch_gradient_against_finite_differences(paper_fuel_route):
    pb, t0, tof, sol = paper_fuel_route
    g0, gt = epoch_gradient(pb, t0, tof, sol)
    ev = EpochEvaluator(pb)
    ev.last = sol
    h = 0.02
    fd0 = (ev.solve(t0 + h, tof).m_f_kg - ev.solve(t0 - h, tof).m_f_kg) / (2 * h)
    fdt = (ev.solve(t0, tof + h).m_f_kg - ev.solve(t0, tof - h).m_f_kg) / (2 * h)
    assert all(p.warm for p in ev.history)
    assert g0 == pytest.approx(fd0, rel=1e-4, abs=1e-6)
    assert gt == pytest.approx(fdt, rel=1e-4, abs=1e-6)
    assert abs(g0) > 0.01     # docs/model-facts.md#earth-mars-landscape: the printed epochs are not stationary in DE421


def test_route_on_a_neighbour_problem():
    """Not the paper's spacecraft nor window: 0.4 N, 1200 kg, 4230 + 420 d, arctan smoothing
    (its fuel start has lambda_m0 ~ 0.21, not the paper's 0.5)."""
    pb = earth_mars().with_spacecraft(thrust_n=0.4, m0_kg=1200.0)
    sol = solve_leg(pb.leg_problem(4230.0, 420.0), TwoBodyRouteOptions(smoothing="fuel_atan"))
    assert sol.converged and sol.law == "bang_bang"
    assert sol.residual_norm < 1e-9
    assert sol.energy_m_f_kg < sol.m_f_kg < 1200.0   # fuel-optimal beats the energy solution
    assert len(sol.switch_times_s) >= 1


# --- stored solution, re-propagated independently --------------------------------------------

def test_stored_earth_mars_solution_reproduces_in_stored_units():
    rec = solution_io.load("paper001-earth-mars")
    for k in ("problem", "dynamics", "frame", "ephemeris", "mu_sun_km3_s2", "spacecraft",
              "nodes", "legs", "m_f_kg", "switch_times_mjd2000"):
        assert k in rec
    leg = rec["legs"][0]
    y, switches = propagate_leg(rec, leg, max_step_days=2.0)
    rM, vM, _ = planet_state(rec["nodes"][-1]["body"], leg["t1_mjd2000"])
    assert np.linalg.norm(y[0:3] - rM) < 50.0                 # km
    assert np.linalg.norm(y[3:6] - vM) < 1e-5                 # km/s
    assert abs(y[13]) < 1e-6                                  # lambda_m(t_f) = 0
    assert y[6] == pytest.approx(rec["m_f_kg"], abs=1e-3)
    sw = (np.array(rec["switch_times_mjd2000"]) - leg["t0_mjd2000"]) * 86400.0
    assert len(switches) == len(sw)
    assert np.allclose(switches, sw, atol=60.0)
    # v_inf along the primer at departure (transversality)
    v_rel = np.array(leg["x0"][3:6]) - planet_state("earth", leg["t0_mjd2000"])[1]
    assert np.linalg.norm(v_rel) == pytest.approx(rec["nodes"][0]["vinf_km_s"], rel=1e-12)
    primer = -np.array(leg["lambda0"][3:6])
    cos = v_rel @ primer / np.linalg.norm(v_rel) / np.linalg.norm(primer)
    assert math.degrees(math.acos(min(1.0, cos))) < 1e-5
