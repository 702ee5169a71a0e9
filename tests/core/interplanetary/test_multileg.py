"""Paper 001, two-body multiple shooting (Table 1 nodes, sections 4.2-4.3): problem data,
the chain solver against single shooting, transversality, gradients, and the stored
Earth-Venus / Earth-Apophis-Earth solutions re-propagated independently of the solver."""
from __future__ import annotations

import json
import math
import os
from dataclasses import replace

import numpy as np
import pytest

from orbit_opt.ephemeris import body_state
from orbit_opt.interplanetary import ProblemError, earth_mars, multileg
from orbit_opt.interplanetary import store as solution_io
from orbit_opt.interplanetary.cases import PAPER_SOLUTIONS, builtin_p001, by_name
from orbit_opt.interplanetary.chain_shooting import (
    ChainError,
    ChainNode,
    ChainProblem,
    MultiShooter,
)
from orbit_opt.interplanetary.leg_route import solve_leg
from orbit_opt.interplanetary.problem import InterplanetaryProblem, Node

from two_body_reference import propagate_leg

DAY = 86400.0


# --- problem data -------------------------------------------------------------------------------

def test_builtin_problems_and_dict_round_trip():
    pbs = builtin_p001()
    assert [p.name for p in pbs] == ["paper001-earth-mars", "paper001-earth-venus",
                                     "paper001-earth-apophis-earth", "paper001-gtoc3"]
    for pb in pbs:
        d = pb.to_dict()
        d2 = json.loads(json.dumps(d, allow_nan=False))     # strictly JSON-able
        back = InterplanetaryProblem.from_dict(d2)
        assert back == pb
        n_extra = sum(nd.type in ("rendezvous", "gravity_assist") for nd in pb.nodes[1:-1])
        assert len(multileg.chi_bounds(pb)) == len(multileg.chi_names(pb)) == 1 + pb.n_legs + n_extra
    ev = by_name("earth-venus")
    assert [n.type for n in ev.nodes] == ["departure"] + ["free_point"] * 4 + ["rendezvous"]
    assert multileg.chi_bounds(ev)[0] == (2000.0, 2110.0)
    assert sum(b[1] for b in ev.tof_bounds_days) == 1170.0       # docs/model-facts.md#earth-venus-landscape: TOF 800-1170 d


def _bad(d, path, value):
    d = json.loads(json.dumps(d))
    obj = d
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value
    return d


@pytest.mark.parametrize("path,value,match", [
    (("nodes", 1, "body"), "vulcan", r"nodes\[1\]\.body"),
    (("t0_bounds_mjd2000",), [80000.0, 80100.0], r"t0_bounds_mjd2000.*DE421"),
    (("t0_bounds_mjd2000",), [4300.0, 4000.0], r"t0_bounds_mjd2000"),
    (("t0_bounds_mjd2000",), [], r"t0_bounds_mjd2000"),
    (("tof_bounds_days", 0), [-10.0, 200.0], r"tof_bounds_days\[0\]"),
    (("tof_bounds_days", 1), [300.0, 100.0], r"tof_bounds_days\[1\]"),
    (("nodes", 0, "vinf_km_s"), -1.0, r"nodes\[0\]\.vinf_km_s"),
    (("nodes", 0, "vinf_km_s"), float("nan"), r"nodes\[0\]\.vinf_km_s"),
    (("spacecraft", "thrust_n"), float("nan"), r"spacecraft\.thrust_n"),
    (("nodes", 0, "type"), "flyby", r"nodes\[0\]\.type"),
    (("nodes", 2, "type"), "free_point", r"nodes\[-1\]\.type|nodes\[2\]"),
    (("t0_bounds_mjd2000",), [float("nan"), 5000.0], r"t0_bounds_mjd2000"),
])
def test_problem_validation_names_the_field(path, value, match):
    d = by_name("earth-apophis-earth").to_dict()
    with pytest.raises(ProblemError, match=match):
        InterplanetaryProblem.from_dict(_bad(d, path, value))


def test_body_without_elements_is_rejected(monkeypatch):
    import copy

    from orbit_opt.ephemeris import small_bodies
    cat = copy.deepcopy(small_bodies.catalogue())
    cat["bodies"]["2000 SG344"]["elements"] = None
    monkeypatch.setattr(small_bodies, "catalogue", lambda: cat)
    from orbit_opt.interplanetary.cases import earth_apophis_earth
    d = earth_apophis_earth().to_dict()
    with pytest.raises(ProblemError, match=r"nodes\[1\]\.body.*no elements"):
        InterplanetaryProblem.from_dict(_bad(d, ("nodes", 1, "body"), "2000 SG344"))


def test_gtoc3_problem_data():
    """Table 4 as chi bounds; the paper's chi lies inside them and within the 10 years."""
    pb = by_name("gtoc3")
    assert [(n.type, n.body) for n in pb.nodes] == [
        ("departure", "earth"), ("rendezvous", "1991 VG"), ("gravity_assist", "earth"),
        ("rendezvous", "2001 GP2"), ("rendezvous", "2000 SG344"), ("rendezvous", "earth")]
    names = multileg.chi_names(pb)
    assert names == ["t0_mjd2000"] + [f"tof_{k}_days" for k in range(5)] + [
        "stay_1_days", "stay_3_days", "stay_4_days", "rp_2_km"]
    b = dict(zip(names, multileg.chi_bounds(pb)))
    assert b["t0_mjd2000"] == (6000.0, 6800.0) and b["tof_1_days"] == (400.0, 800.0)
    assert b["tof_4_days"] == (500.0, 900.0) and b["stay_3_days"] == (60.0, 440.0)
    assert b["rp_2_km"][0] == pytest.approx(6678.137)
    chi = PAPER_SOLUTIONS["paper001-gtoc3"]["chi"]
    assert all(lo <= x <= hi for x, (lo, hi) in zip(chi, multileg.chi_bounds(pb)))
    assert multileg.mission_days(pb, chi) == pytest.approx(3614.1)
    assert multileg.mission_days(pb, chi) <= pb.max_mission_days == 3652.5
    ep = multileg.node_epochs(pb, chi)
    assert ep[1] == pytest.approx((7146.1, 7234.2)) and ep[-1][0] == pytest.approx(10180.2)
    with pytest.raises(ProblemError, match="max_mission_days"):
        replace(pb, max_mission_days=1000.0)      # below the shortest mission the bounds allow


def test_rows_beyond_the_mission_length_are_infeasible_without_a_solve():
    from orbit_opt import catalogue
    from orbit_opt.interplanetary.work import energy_rows
    tb = catalogue.builtin("paper001-gtoc3")
    ub = [hi for _, hi in multileg.chi_bounds(tb.interplanetary)]      # 4760 days of legs
    out = energy_rows(tb, [ub])
    assert out.shape == (1, 2) and out[0, 1] == 0.0 and math.isnan(out[0, 0])


def test_gravity_assist_node_needs_rp_bounds():
    with pytest.raises(ProblemError, match="rp_bounds_km"):
        Node("gravity_assist", "earth")
    with pytest.raises(ProblemError, match="rp_bounds_km"):
        Node("gravity_assist", "earth", rp_bounds_km=(7000.0, 6000.0))
    nd = Node("gravity_assist", "earth", rp_bounds_km=(6678.0, 50000.0))
    assert nd.mu_body == pytest.approx(398600.436)


def test_chain_validation():
    r, v, _ = body_state("earth", 4000.0)
    dep = ChainNode("departure", 0.0, tuple(r), tuple(v))
    with pytest.raises(ChainError, match=r"nodes\[-1\]"):
        ChainProblem((dep, ChainNode("free_point", DAY)), 1500, 0.3, 3000, 1.3e11)
    with pytest.raises(ChainError, match="duration"):
        ChainProblem((dep, ChainNode("rendezvous", 0.0, tuple(r), tuple(v))), 1500, 0.3, 3000,
                     1.3e11)


# --- multiple shooting = single shooting ---------------------------------------------------------

def _earth_mars_with_free_points():
    base = earth_mars()
    pb = replace(base, nodes=(base.nodes[0], Node("free_point", None), Node("free_point", None),
                              base.nodes[1]),
                 tof_bounds_days=((100.0, 200.0), (100.0, 200.0), (100.0, 200.0)))
    t0, t1 = 4260.62, 4735.1
    return base, pb, t0, t1, [t0, 150.0, 170.0, t1 - t0 - 320.0]


@pytest.mark.parametrize("energy_init", ["legwise", "target_homotopy"])
def test_multiple_shooting_with_free_points_equals_single_shooting(energy_init):
    base, pb, t0, t1, chi = _earth_mars_with_free_points()
    ms = multileg.solve_at(pb, chi, energy_init=energy_init)
    ss = solve_leg(base.leg_problem(t0, t1 - t0))
    assert ms.converged and ms.law == "bang_bang" and ss.converged
    assert ms.m_f_kg == pytest.approx(ss.m_f_kg, rel=1e-6)
    assert len(ms.switch_times_s) == len(ss.switch_times_s)
    sw_ss = np.array(ss.switch_times_s) + t0 * DAY
    assert np.allclose(ms.switch_times_s, sw_ss, atol=60.0)
    # the same extremal: the departure costates agree
    assert np.allclose(ms.legs[0]["lambda0"], ss.lambda0, rtol=1e-5, atol=1e-12)
    # free-point epochs do not matter at a solution: dJ/dt_i = H^- - H^+ = 0
    g = multileg.costate_time_gradient(pb, chi, ms)
    assert abs(g[1] - g[2]) < 1e-6 and abs(g[2] - g[3]) < 1e-6


def test_the_exact_solve_after_smoothing_gets_the_longer_newton(monkeypatch):
    """A route's one exact bang-bang solve from the smoothed walk's end runs up to
    BANG_BANG_NFEV evaluations; a warm step along a family (fuel_z0) keeps the default."""
    from orbit_opt.interplanetary import chain_route
    _, pb, _, _, chi = _earth_mars_with_free_points()
    seen = []
    solve = MultiShooter.solve

    def spy(self, z0, max_nfev=60, offset=None):
        if self.law == "bang_bang":
            seen.append(max_nfev)
        return solve(self, z0, max_nfev, offset)

    monkeypatch.setattr(MultiShooter, "solve", spy)
    sol = multileg.solve_at(pb, chi)
    assert sol.converged and seen == [chain_route.BANG_BANG_NFEV]
    seen.clear()
    cp = multileg.chain_problem(pb, chi)
    warm = chain_route.solve_chain(cp, None, fuel_z0=sol.z)
    assert warm.converged and seen == [60]


# --- flyby: transversality and gradients ---------------------------------------------------------

@pytest.fixture(scope="module")
def eae_paper():
    pb = by_name("earth-apophis-earth")
    chi = [4672.19, 200.58, 438.68]
    return pb, chi, multileg.solve_at(pb, chi)


def test_flyby_chain_conditions(eae_paper):
    pb, chi, sol = eae_paper
    assert sol.converged and sol.law == "bang_bang" and sol.residual_norm < 1e-9
    a, b = sol.legs
    r_ap, _, _ = body_state("apophis", chi[0] + chi[1])
    assert np.linalg.norm(a["xf"][0:3] - r_ap) < 1e-3                  # km
    assert np.allclose(a["xf"][3:7], b["x0"][3:7], rtol=0, atol=1e-9)  # v, m continuous
    assert np.allclose(a["lambda_f"][3:7], b["lambda0"][3:7], rtol=1e-8, atol=1e-12)
    assert np.linalg.norm(a["lambda_f"][0:3] - b["lambda0"][0:3]) > 1e-3 * np.linalg.norm(
        b["lambda0"][0:3])                                             # lambda_r jumps
    # departure: |v_inf| = 2.5 km/s along the primer -lambda_v(t0)
    _, vE, _ = body_state("earth", chi[0])
    vrel = a["x0"][3:6] - vE
    assert np.linalg.norm(vrel) == pytest.approx(2.5, rel=1e-12)
    cos = -vrel @ a["lambda0"][3:6] / np.linalg.norm(vrel) / np.linalg.norm(a["lambda0"][3:6])
    assert abs(cos) == pytest.approx(1.0, abs=1e-10)      # transversality: parallel
    # here the anti-primer extremal (cos = -1: v_inf along +lambda_v) is the maximum of m_f
    # over the direction: rotating u by 5 mrad either way loses mass (second order)
    assert cos < 0
    # (the four roots are 1421.663, 1421.695, 1421.832, 1421.829 kg against 1421.895, the same
    # to 1e-6 kg under one-ulp changes of chi or sol.z and tolerance 1e-12..1e-14; whether the
    # direct solve of the first one converges is not: where it does not, the retry does)
    rot = multileg.direction_check(pb, chi, sol, angle=0.005)
    assert all(np.isfinite(rot)) and max(rot) < sol.m_f_kg - 0.05
    assert abs(b["lambda_f"][6]) < 1e-9
    assert 1400.0 < sol.m_f_kg < 1500.0


def test_the_energy_row_model_is_the_routes_first_stage(eae_paper, monkeypatch):
    """The global stage's chain row (work.energy_rows) runs the energy stage alone: the same
    m_f as the full route's energy stage, and NaN (not converged) where that fails."""
    from orbit_opt import catalogue
    from orbit_opt.interplanetary.work import energy_rows
    pb, chi, sol = eae_paper
    assert multileg.energy_m_f_at(pb, chi) == sol.energy_m_f_kg
    out = energy_rows(catalogue.builtin("paper001-earth-apophis-earth"), [chi])
    assert out[0, 0] == sol.energy_m_f_kg and out[0, 1] == 1.0
    failed = type("Result", (), {"converged": False, "z": None})()
    monkeypatch.setattr(multileg, "energy_chain", lambda *a, **k: (None, failed))
    assert math.isnan(multileg.energy_m_f_at(pb, chi))
    assert energy_rows(catalogue.builtin("paper001-earth-apophis-earth"), [chi])[0, 1] == 0.0


def test_direction_check_retries_a_rotated_solve_that_fails(eae_paper, monkeypatch):
    """Every first solve of a shooter stopped after 4 evaluations (not converged; a host
    whose last bits send hybr astray): direction_check still finds the four roots (the
    retry of _rotation_walk), not NaN."""
    from orbit_opt.interplanetary.chain_shooting import MultiShooter
    pb, chi, sol = eae_paper
    rot = multileg.direction_check(pb, chi, sol, angle=0.005)
    solve, starved_calls = MultiShooter.solve, []

    def starved(self, z0, max_nfev=60, offset=None):
        if not getattr(self, "_starved", False):
            self._starved = True
            starved_calls.append(1)
            return replace(solve(self, z0, 4, offset), converged=False)
        return solve(self, z0, max_nfev, offset)

    monkeypatch.setattr(MultiShooter, "solve", starved)
    again = multileg.direction_check(pb, chi, sol, angle=0.005)
    assert len(starved_calls) > 4              # the retries ran (on shooters of their own)
    assert np.allclose(again, rot, rtol=0, atol=1e-6)


def test_flyby_costate_gradient_against_finite_differences(eae_paper):
    pb, chi, sol = eae_paper
    g = multileg.costate_time_gradient(pb, chi, sol)
    ev = multileg.ChainEvaluator(pb)
    gfd = multileg.gradient(pb, chi, sol, ev, fd=True, h_days=0.01)
    assert np.allclose(g, gfd, rtol=1e-3, atol=2e-4), (g, gfd)
    assert abs(g[0]) > 0.1          # the printed epochs are not stationary here


# --- gravity assist --------------------------------------------------------------------------------

def test_gravity_assist_transversality_and_rp_from_turn_angle():
    """Node residuals of a gravity assist: g1, g2 vanish for a turn that matches r_p, and the
    lambda_v rows are eqs. (16)-(17) of the two constraints."""
    r, v, _ = body_state("earth", 5000.0)
    mu_e, rp = 398600.436, 8000.0
    dep = ChainNode("departure", 0.0, tuple(r), tuple(v), vinf_km_s=1.0,
                    vinf_direction=tuple(v))
    rE, vE, _ = body_state("earth", 5365.0)
    ga = ChainNode("gravity_assist", 365.0 * DAY, tuple(rE), tuple(vE), mu_body_km3_s2=mu_e,
                   rp_km=rp)
    rM, vM, _ = body_state("mars", 5700.0)
    pb = ChainProblem((dep, ga, ChainNode("rendezvous", 700.0 * DAY, tuple(rM), tuple(vM))),
                      1500.0, 0.3, 3000.0, 132712440040.9446)
    ms = MultiShooter(pb, "bang_bang")
    sc = ms.sc
    vinf = 4.0
    e = 1.0 + rp * vinf ** 2 / mu_e
    turn = 2.0 * math.asin(1.0 / e)
    a = np.array([vinf, 0.0, 0.0])
    bvec = vinf * np.array([math.cos(turn), math.sin(turn), 0.0])
    vm, vp = (np.asarray(vE) + a) / sc.vu_km_s, (np.asarray(vE) + bvec) / sc.vu_km_s
    g1, g2, dgm, dgp = ms._ga_terms(1, vm, vp)
    assert abs(g1) < 1e-15 and abs(g2) < 1e-15
    # a wider turn violates g2 with the sign of cos
    g1w, g2w, _, _ = ms._ga_terms(1, vm, (np.asarray(vE) + vinf * np.array(
        [math.cos(turn + 0.1), math.sin(turn + 0.1), 0.0])) / sc.vu_km_s)
    assert abs(g1w) < 1e-15 and g2w < 0
    # dg/dv^- by differences
    h = 1e-7
    for i in range(3):
        d = np.zeros(3)
        d[i] = h
        num = (np.array(ms._ga_terms(1, vm + d, vp)[:2]) - np.array(ms._ga_terms(1, vm - d, vp)[:2])) / (2 * h)
        assert np.allclose(num, dgm[:, i], rtol=1e-6, atol=1e-9)
        num = (np.array(ms._ga_terms(1, vm, vp + d)[:2]) - np.array(ms._ga_terms(1, vm, vp - d)[:2])) / (2 * h)
        assert np.allclose(num, dgp[:, i], rtol=1e-6, atol=1e-9)
    assert ms.n == 7 + 13 and len(ms.residual(np.zeros(ms.n))[0]) == 13 + 7


# --- stored solutions, re-propagated independently -------------------------------------------------

def _propagate(rec, leg):
    """(final state, switch epochs [MJD2000]) of a stored leg, independently re-propagated."""
    y, sw = propagate_leg(rec, leg, max_step_days=4.0)
    return y, [leg["t0_mjd2000"] + t / DAY for t in sw]


STORED = ["paper001-earth-venus", "paper001-earth-apophis-earth", "paper001-gtoc3"]


@pytest.mark.parametrize("name", STORED)
def test_stored_chain_solution_reproduces(name):
    path = os.path.join(solution_io.SOLUTIONS_DIR, name + ".json")
    if not os.path.exists(path):
        pytest.skip(f"{name}.json not stored")
    rec = solution_io.load(name)
    for k in ("problem", "dynamics", "frame", "ephemeris", "mu_sun_km3_s2", "spacecraft",
              "nodes", "legs", "m_f_kg", "switch_times_mjd2000"):
        assert k in rec
    nodes, legs = rec["nodes"], rec["legs"]
    assert len(legs) == len(nodes) - 1
    pb = InterplanetaryProblem.from_dict(rec["problem_definition"])
    assert pb.name == rec["problem"]
    switches = []
    for k, leg in enumerate(legs):
        y, sw = _propagate(rec, leg)
        switches += sw
        nd = nodes[k + 1]
        assert leg["t1_mjd2000"] == pytest.approx(nd["t_mjd2000"], abs=1e-9)
        if k + 1 < len(legs):
            nxt = np.array(legs[k + 1]["x0"] + legs[k + 1]["lambda0"])
            if nd["type"] == "free_point":
                assert np.linalg.norm(y[0:3] - nxt[0:3]) < 1.0                    # km
                assert np.linalg.norm(y[3:6] - nxt[3:6]) < 1e-6
                assert np.allclose(y[7:14], nxt[7:14], rtol=1e-5, atol=1e-12)
            elif nd["type"] == "flyby":
                rb, _, _ = body_state(nd["body"], nd["t_mjd2000"])
                assert np.linalg.norm(y[0:3] - rb) < 1.0
                assert np.linalg.norm(nxt[0:3] - rb) < 1e-3
                assert np.linalg.norm(y[3:6] - nxt[3:6]) < 1e-6
                assert np.allclose(y[10:14], nxt[10:14], rtol=1e-5, atol=1e-12)
            elif nd["type"] == "rendezvous":
                # arrive on the body, stay, leave from it at t_leave (Table 1, eq. 19)
                rb, vb, _ = body_state(nd["body"], nd["t_mjd2000"])
                assert np.linalg.norm(y[0:3] - rb) < 1.0                               # km
                assert np.linalg.norm(y[3:6] - vb) < 1e-5                              # km/s
                t_leave = nd.get("t_leave_mjd2000", nd["t_mjd2000"])
                assert legs[k + 1]["t0_mjd2000"] == pytest.approx(t_leave, abs=1e-9)
                stay = t_leave - nd["t_mjd2000"]
                lo, hi = rec["chi_bounds"].get(f"stay_{k + 1}_days", [0.0, 0.0])
                assert lo - 1e-9 <= stay <= hi + 1e-9
                ro, vo, _ = body_state(nd["body"], t_leave)
                assert np.linalg.norm(nxt[0:3] - ro) < 1e-3 and np.linalg.norm(nxt[3:6] - vo) < 1e-9
                assert y[13] == pytest.approx(nxt[13], abs=1e-9)                   # lambda_m
            elif nd["type"] == "gravity_assist":
                # unpowered: r on the body, |v_inf| continuous, turn as r_p >= r_p,min gives
                rb, vb, _ = body_state(nd["body"], nd["t_mjd2000"])
                assert np.linalg.norm(y[0:3] - rb) < 1.0
                assert np.linalg.norm(nxt[0:3] - rb) < 1e-3
                a_, b_ = y[3:6] - vb, nxt[3:6] - vb
                assert np.linalg.norm(b_) == pytest.approx(np.linalg.norm(a_), rel=1e-6)
                rp, mu_b = nd["rp_km"], nd["mu_body_km3_s2"]
                assert rp >= rec["chi_bounds"][f"rp_{k + 1}_km"][0] - 1e-9
                turn = math.acos(np.clip(a_ @ b_ / np.linalg.norm(a_) / np.linalg.norm(b_), -1, 1))
                assert turn == pytest.approx(2 * math.asin(1 / (1 + rp * (a_ @ a_) / mu_b)),
                                             abs=1e-5)
                assert y[13] == pytest.approx(nxt[13], abs=1e-9)
            assert y[6] == pytest.approx(nxt[6], abs=1e-4)                         # mass
        else:
            rb, vb, _ = body_state(nd["body"], nd["t_mjd2000"])
            assert np.linalg.norm(y[0:3] - rb) < 1.0                               # km
            assert np.linalg.norm(y[3:6] - vb) < 1e-5                              # km/s
            assert abs(y[13]) < 1e-6                                               # lambda_m(t_f)
            assert y[6] == pytest.approx(rec["m_f_kg"], abs=1e-3)
    assert len(switches) == len(rec["switch_times_mjd2000"])
    assert np.allclose(switches, rec["switch_times_mjd2000"], atol=1e-3)           # days
    # the departure v_inf along the primer
    dep = nodes[0]
    _, vE, _ = body_state(dep["body"], dep["t_mjd2000"])
    vrel = np.array(legs[0]["x0"][3:6]) - vE
    assert np.linalg.norm(vrel) == pytest.approx(dep["vinf_km_s"], abs=1e-12)
    if dep["vinf_km_s"] > 0:     # transversality: v_inf parallel to lambda_v(t0)
        lv = -np.array(legs[0]["lambda0"][3:6])
        assert abs(vrel @ lv) / np.linalg.norm(vrel) / np.linalg.norm(lv) == pytest.approx(1.0, abs=1e-10)
    # chi within its bounds, the mission within its length
    for n, x in rec["chi"].items():
        lo, hi = rec["chi_bounds"][n]
        assert lo - 1e-9 <= x <= hi + 1e-9
    if pb.max_mission_days is not None:
        assert nodes[-1]["t_mjd2000"] - nodes[0]["t_mjd2000"] <= pb.max_mission_days + 1e-6
