"""Paper 001 section 5.5.2 (GTO -> spiral -> L1 halo): the spiral, the omega search, the
multiple-shooting leg, the GTO definition's validation. The stored solution itself is checked
by tests/core/cr3bp/test_transfer.py::test_stored_gto_l1halo_meets_boundary_conditions."""
import math
import os

import numpy as np
import pytest
from cr3bp_reference import gto_def, problem_of, stored_gto, z_of

from orbit_opt.cr3bp import EARTH_MOON, spiral, store
from orbit_opt.cr3bp.definition import from_definition, to_definition
from orbit_opt.cr3bp.gto import GtoToHaloProblem
from orbit_opt.cr3bp.leg import LegSolver
from orbit_opt.cr3bp.nlp import ChiEvaluator, Point
from orbit_opt.cr3bp.omega_search import OmegaSearchOptions, search_omega
from orbit_opt.cr3bp.problem import HaloToHaloProblem
from orbit_opt.cr3bp.segmented_leg import MultipleShootingLegSolver
from orbit_opt.spacecraft import Spacecraft

C = EARTH_MOON
MU = C.mu
SC = Spacecraft(1000.0, 0.5, 3000.0)
T, CEX = C.thrust(SC), C.exhaust_velocity(SC)
RP = (6378.137 + 400.0) / C.length_km
RA = 42164.0 / C.length_km


# ---------------------------------------------------------------------------------- spiral

def test_gto_perigee_state_geometry():
    s = spiral.gto_perigee_state(RP, RA, 0.7, MU)
    r = s[:3] - np.array([-MU, 0, 0])
    v_in = s[3:6] + np.array([-r[1], r[0], 0.0])
    assert np.linalg.norm(r) == pytest.approx(RP, rel=1e-14)
    assert math.atan2(r[1], r[0]) == pytest.approx(0.7, abs=1e-14)
    assert np.dot(r, v_in) == pytest.approx(0.0, abs=1e-14)
    a = 1.0 / (2.0 / RP - np.dot(v_in, v_in) / (1 - MU))     # vis-viva semi-major axis
    assert a == pytest.approx((RP + RA) / 2, rel=1e-13)
    assert np.cross(r, v_in)[2] > 0
    with pytest.raises(ValueError):
        spiral.gto_perigee_state(RA, RP, 0.0, MU)


@pytest.fixture(scope="module")
def sp():
    return spiral.propagate(spiral.gto_perigee_state(RP, RA, 1.0, MU), 14.0, MU, T, CEX)


def test_spiral_mass_decreases_at_thrust_over_exhaust_speed(sp):
    # kg/s: 0.5 N / (3000 s * 9.80665 m/s^2) = 1.6996e-5 kg/s
    mdot_kg_s = SC.thrust_n / (SC.isp_s * SC.g0_m_s2)
    for tau in (0.5, 3.0, 9.0, 14.0):
        m_kg = sp.state(tau)[6] * SC.m0_kg
        assert m_kg == pytest.approx(SC.m0_kg - mdot_kg_s * tau * C.time_s, rel=1e-12)
        assert sp.mass(tau) == pytest.approx(sp.state(tau)[6], rel=1e-13)


def test_spiral_jacobi_energy_rises_monotonically_at_thrust_times_speed(sp):
    taus = np.linspace(0.0, 14.0, 2801)
    ej = np.array([spiral.jacobi_energy(sp.state(t), MU) for t in taus])
    assert np.all(np.diff(ej) > 0)                       # strictly increasing
    # dE_J/dt = (T/m) |v| (tangential thrust does work v . a on the synodic energy)
    for tau in (1.0, 7.3, 13.0):
        h = 2e-6
        d = (spiral.jacobi_energy(sp.state(tau + h), MU)
             - spiral.jacobi_energy(sp.state(tau - h), MU)) / (2 * h)
        s = sp.state(tau)
        assert d == pytest.approx(T / s[6] * np.linalg.norm(s[3:6]), rel=1e-6)
    # and the spiral climbs from a GTO to beyond GEO: Kepler energy too, on the whole
    assert spiral.kepler_energy(sp.state(14.0), MU) > spiral.kepler_energy(sp.state(0.0), MU) + 5


def test_spiral_rate_matches_dense_output(sp):
    for tau in (2.0, 11.0):
        h = 1e-5
        fd = (sp.state(tau + h) - sp.state(tau - h)) / (2 * h)
        assert np.allclose(sp.rate(tau), fd, rtol=1e-6, atol=1e-8)


# ---------------------------------------------------------------------------- omega search

@pytest.mark.parametrize("energy", ["kepler", "jacobi"])
def test_omega_search_is_a_max_over_its_neighbourhood(energy):
    tau_max = 10.0      # a shorter spiral keeps the test short; the method is the same
    r = search_omega(RP, RA, tau_max, MU, T, CEX, OmegaSearchOptions(energy=energy))
    assert 0.0 <= r.omega < 2 * math.pi
    e = lambda om: spiral.final_energy(spiral.gto_perigee_state(RP, RA, om, MU), tau_max,
                                       MU, T, CEX, energy)
    assert e(r.omega) == pytest.approx(r.energy, rel=1e-12)
    for d in (1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1):
        for sgn in (-1, 1):
            assert e(r.omega + sgn * d) <= r.energy + 1e-12
    # better than every point of a coarse global grid
    grid = max(e(om) for om in np.linspace(0, 2 * math.pi, 48, endpoint=False))
    assert r.energy >= grid - 1e-12


# ----------------------------------------------------------------------- multiple shooting

def test_multiple_shooting_reproduces_single_shooting_l1l2():
    path = store.solution_path("l1halo-l2halo")
    if not os.path.exists(path):
        pytest.skip("no stored L1 -> L2 solution")
    rec = store.load("l1halo-l2halo")
    pb = HaloToHaloProblem()
    chi = np.array([rec["chi"][k] for k in pb.chi_names])
    x0, xf, tof = pb.boundary(chi)
    z = np.array(rec["legs"][0]["lambda0"], float)
    z[:6] /= rec["spacecraft"]["m0_kg"]
    single = LegSolver(pb.spacecraft, pb.constants)
    ms = MultipleShootingLegSolver(pb.spacecraft, pb.constants, segments=3)
    assert ms.n_unknowns("bang_bang") == 7 + 2 * 14 and ms.n_unknowns("energy") == 6 + 2 * 12
    r1 = single.bang_bang(x0, xf, tof, z)
    r3 = ms.bang_bang(x0, xf, tof, z)            # lifted through the nodes, then Newton
    assert r1.converged and r3.converged
    assert r3.m_f == pytest.approx(r1.m_f, abs=1e-10)
    assert np.allclose(r3.z[:7], r1.z, rtol=1e-7, atol=1e-10)
    assert np.allclose(r3.switch_times, r1.switch_times, atol=1e-7)
    # the block Jacobian equals plain differences of the whole residual
    J, F = ms.jacobian(x0, xf, tof, r3.z, "fuel_exp", 4.0)
    zz = r3.z.copy()
    for j in (0, 5, 7 + 3, 7 + 14 + 10):
        h = 1e-6 * max(abs(zz[j]), 1e-3)
        zp, zm = zz.copy(), zz.copy()
        zp[j] += h
        zm[j] -= h
        col = (ms.residual(x0, xf, tof, zp, "fuel_exp", 4.0)[0]
               - ms.residual(x0, xf, tof, zm, "fuel_exp", 4.0)[0]) / (2 * h)
        assert np.allclose(J[:, j], col, rtol=1e-4, atol=1e-6)


def test_stored_gto_leg_is_a_bang_bang_root_and_its_costate_gradient_is_right():
    rec = stored_gto()
    pb = problem_of(rec)
    chi = np.array([rec["chi"][k] for k in pb.chi_names])
    x0, xf, tof = pb.boundary(chi)
    assert np.allclose(x0[:6], rec["legs"][0]["x0"][:6], atol=1e-12)
    leg = pb.leg_solver()
    r = leg.bang_bang(x0, xf, tof, z_of(rec))
    assert r.converged and r.m_f * pb.spacecraft.m0_kg == pytest.approx(rec["m_f_kg"], abs=1e-7)
    ev = ChiEvaluator(pb, leg=leg)
    g = ev.costate_gradient(chi, r)
    start = Point(chi, r)
    for j, h in ((0, 1e-5), (1, 1e-5), (2, 1e-5)):
        cp, cm = chi.copy(), chi.copy()
        cp[j] += h
        cm[j] -= h
        rp, rm = ev.track(cp, start), ev.track(cm, start)
        assert rp.converged or rm.converged
        # includes the departure-mass term d m0 / d tau_s = -T/c for j = 1
        if rp.converged and rm.converged:
            assert g[j] == pytest.approx((rp.m_f - rm.m_f) / (2 * h), rel=1e-4, abs=1e-8)
        else:
            # the NLP may stop where a thrust arc is about to be born (a kink of m_f): the
            # extremal family then ends on one side, and the costate gradient is the
            # derivative on the side it continues to
            side, s = (rp, 1.0) if rp.converged else (rm, -1.0)
            assert g[j] == pytest.approx(s * (side.m_f - r.m_f) / h, rel=1e-3, abs=1e-7)


def test_gto_definition_round_trip():
    p = from_definition(gto_def())
    assert isinstance(p, GtoToHaloProblem)
    assert p.perigee_altitude_km == 400.0 and p.apogee_radius_km == 42164.0
    assert p.omega is None and p.tau_s_bounds == (0.0, 18.39)
    assert p.tau_h_bounds[1] == pytest.approx(2.745919365504919, rel=1e-9)
    assert to_definition(p) == gto_def()


@pytest.mark.parametrize("edits, expect", [
    (dict(departure__perigee_altitude_km=0.0), "departure.perigee_altitude_km"),
    (dict(departure__perigee_altitude_km=-300.0), "departure.perigee_altitude_km"),
    (dict(departure__perigee_altitude_km=float("nan")), "departure.perigee_altitude_km"),
    (dict(departure__perigee_altitude_km="high"), "departure.perigee_altitude_km"),
    (dict(departure__apogee_radius_km=5000.0), "departure.apogee_radius_km"),
    (dict(departure__apogee_radius_km=6500.0), "departure.apogee_radius_km"),
    (dict(departure__apogee_radius_km=400000.0), "departure.apogee_radius_km"),
    (dict(departure__omega=7.0), "departure.omega"),
    (dict(departure__tau_max=-1.0), "departure.tau_max"),
    (dict(departure__tau_max=400.0), "departure.tau_max"),
    (dict(departure__energy="potential"), "departure.energy"),
    (dict(departure__type="circular"), "departure.type"),
    (dict(departure__inclination=0.3), "departure.inclination: unknown field"),
    (dict(tau_s_bounds=[0.0, 30.0]), "tau_s_bounds"),
    (dict(tau_s_bounds=[5.0, 1.0]), "tau_s_bounds"),
    (dict(tof_days=[10.0, float("inf")]), "tof_days"),
    (dict(segments=0), "segments"),
    (dict(arrival__az_km=-5.0), "arrival"),
])
def test_bad_gto_definitions_are_rejected_naming_the_field(edits, expect):
    with pytest.raises(ValueError) as e:
        from_definition(gto_def(**edits))
    assert expect in str(e.value), str(e.value)
