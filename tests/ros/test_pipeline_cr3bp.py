"""Issue 12: paper 001's Earth-Moon CR3BP transfers through real processes (problem_server,
de_manager, 2 evaluators, refiner, recorder): the multistep strategy for dynamics "cr3bp"
(DE over chi with warm-started energy rows, then fuel start -> smoothing -> bang-bang -> NLP
as jobs), the record re-propagated by this test's own reference equations, progress in the
MCAP log, the synodic report, 1 vs 2 evaluators identical, user-defined CR3BP problems and
their errors, the circular case requestable (a tiny budget ends with its reason), a circular
problem with the initial kick Delta v0 (section 5.4.1) solved with a tiny budget.

The solved case is a user-defined L1 -> L2 problem with a narrowed box around the paper's
printed chi (TOF 12-15 d, tau_h1 0.2-0.5, tau_h2 1.3-1.7 TU) and an 8 x 3 DE, so that the
whole file runs in about a minute; the catalogue entry with Tables 9-10's full box is
measured by research/cr3bp_pipeline.py.
"""
import copy
import json
import os

import numpy as np
import pytest

from orbit_opt import catalogue
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S
from orbit_opt_nodes import convert, report

import rosutil
from cr3bp_reference import check_stored, ref_halo_state, ref_propagate

L1L2 = "paper001-l1halo-l2halo"
USER = "user-l1l2-box"


def _user_problem():
    d = catalogue.builtin(L1L2).to_dict()
    d["name"] = d["definition"]["name"] = USER
    d["definition"].update(tof_days=[12.0, 15.0], tau_h1_bounds=[0.2, 0.5],
                           tau_h2_bounds=[1.3, 1.7])
    # 8 x 2 rows, 2 candidates: converged for each of seeds 1-4 in a local scan
    d["search"].update(population=8, generations=2, energy_starts=4, nlp_rounds=1,
                       nlp_iterations=5, candidates=2, seed=2)
    return d


def _define(graph, d):
    m = M.TransferProblem(name=d["name"], dynamics="cr3bp", definition_json=json.dumps(d))
    return graph.call(S.DefineProblem, "/orbit_opt/define_problem",
                      S.DefineProblem.Request(problem=m))


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cr3bp")
    g = rosutil.Graph.pipeline(tmp, "batch_timeout_s:=60.0", runs_dir=tmp / "runs")
    r = _define(g, _user_problem())
    assert r.ok, r.error
    assert rosutil.wait_until(lambda: USER in g.call(
        S.ListProblems, "/orbit_opt/list_problems", S.ListProblems.Request()).names, 20)
    yield g
    g.close()


@pytest.fixture(scope="module")
def reference(graph):
    return graph.solve(problem=USER, timeout=600)


def test_l1l2_through_the_pipeline_gives_a_record_that_re_propagates(graph, reference):
    run_id, r = reference
    assert r.status == M.TransferResult.STATUS_SUCCESS, r.error
    assert r.method == "multistep"
    d = convert.result_to_dict(r)
    for k in ("status", "m_f_kg", "legs", "switch_times", "spacecraft", "departure", "arrival",
              "mu", "length_unit_km", "time_unit_s", "dynamics", "chi", "tof_days"):
        assert k in d, k
    assert d["dynamics"] == "cr3bp" and d["legs"][0]["law"] == "bang_bang"
    rec = json.loads(r.solution_json)
    # this test's own DOP853 reference (not the manager's check module)
    y, sw = ref_propagate(rec)
    xf = ref_halo_state(rec, rec["arrival"]["tau_h"])
    assert np.max(np.abs(y[0:3] - xf[0:3])) < 1e-7
    assert np.max(np.abs(y[3:6] - xf[3:6])) < 1e-6
    assert abs(y[13]) < 1e-7 and y[6] == pytest.approx(rec["m_f_kg"], abs=1e-6)
    assert len(sw) == len(rec["switch_times"]) >= 2
    # the result's chi is inside the box it was asked for, and the transfer is low-thrust
    lo, hi = np.array([12.0, 0.2, 1.3]), np.array([15.0, 0.5, 1.7])
    chi = np.array([rec["tof_days"], rec["chi"]["tau_h1"], rec["chi"]["tau_h2"]])
    assert np.all(chi >= lo - 1e-9) and np.all(chi <= hi + 1e-9)
    assert 990.0 < rec["m_f_kg"] < 1000.0
    assert list(r.parameter_names) == ["tof_tu", "tau_h1_tu", "tau_h2_tu"]
    assert r.trajectory.frame == "earth_moon_synodic" and len(r.trajectory.t_s) > 100
    assert r.tf_s == pytest.approx(rec["tof_days"] * 86400.0, rel=1e-12)
    stages = {m.stage for m in graph.progress if m.run_id == run_id}
    assert {"candidate", "continuation", "nlp"} <= stages


def test_mcap_log_holds_progress_and_the_report_draws_the_synodic_frame(graph, reference, tmp_path):
    run_id, r = reference
    path = graph.runs_dir / f"{run_id}.mcap"
    assert rosutil.wait_until(lambda: path.exists() and _readable(path), 30)
    run = report.load_run(str(path))
    assert run["result"].solution_json == r.solution_json
    stages = [m.stage for m in run["progress"] if m.run_id == run_id]
    assert "continuation" in stages and "nlp" in stages and "candidate" in stages
    cont = [dict(zip(m.names, m.values)) for m in run["progress"]
            if m.run_id == run_id and m.stage == "continuation"]
    assert any(v["p"] > 64 for v in cont)        # the smoothing went up in p
    # markers in the synodic frame: halos, the Moon, the libration points
    arr = run["markers"][-1]
    assert {m.header.frame_id for m in arr.markers if m.header.frame_id} == {"earth_moon_synodic"}
    ns = {m.ns for m in arr.markers}
    for want in ("departure_halo_L1_", "arrival_halo_L2_", "body_moon_", "libration_points_",
                 "transfer_powered_", "transfer_coast_"):
        assert any(n.startswith(want) for n in ns), (want, ns)
    moon, = [m for m in arr.markers if m.ns.startswith("body_moon_")]
    assert moon.pose.position.x == pytest.approx((1 - rec_mu(r)) * 384.4, rel=1e-9)
    summary = report.report(str(path), str(tmp_path / "report"))
    assert {"trajectory", "thrust"} <= set(summary["figures"])
    assert summary["m_f_kg"] == json.loads(r.solution_json)["m_f_kg"]
    for f in summary["figures"].values():
        assert os.path.getsize(tmp_path / "report" / f) > 10_000


def rec_mu(r):
    return json.loads(r.solution_json)["mu"]


def _readable(path):
    try:
        report.load_run(str(path))
        return True
    except Exception:
        return False


def test_an_evaluator_killed_during_the_candidate_jobs_gives_the_identical_result(graph, reference):
    """SIGKILL the evaluator computing a candidate's fuel start / continuation / NLP job: the
    job is computed again elsewhere and the result is the fault-free one."""
    res = graph.result_after_killing_a_job_holder(USER, timeout=600)
    assert list(res.parameters) == list(reference[1].parameters)
    assert res.solution_json == reference[1].solution_json


def test_one_evaluator_gives_the_identical_result(graph, reference):
    res = graph.result_with_one_evaluator(USER, timeout=600)
    assert list(res.parameters) == list(reference[1].parameters)
    assert res.solution_json == reference[1].solution_json


def test_circular_case_is_requestable_and_a_tiny_budget_ends_with_its_reason(graph):
    """5 DE rows: deterministic; today the fuel start fails there (not_converged, the
    reason named). Should a later route solve it, the record must re-propagate."""
    names = graph.call(S.ListProblems, "/orbit_opt/list_problems", S.ListProblems.Request()).names
    assert L1L2 in names and "paper001-circular-l1halo" in names
    resp = graph.request("search.population=5", "search.generations=0",
                         problem="paper001-circular-l1halo")
    assert resp.accepted, resp.error
    st, res = graph.wait_result(resp.run_id, timeout=600)
    assert st.state == "done"
    if res.status == M.TransferResult.STATUS_NOT_CONVERGED:
        assert "candidate 0" in res.error or "no chi in the bounds" in res.error, res.error
        return
    assert res.status == M.TransferResult.STATUS_SUCCESS, res.error
    rec = json.loads(res.solution_json)
    y, sw = ref_propagate(rec)
    assert np.max(np.abs(y[0:3] - ref_halo_state(rec, rec["arrival"]["tau_h"])[0:3])) < 1e-7
    assert len(sw) == len(rec["switch_times"])


def test_gto_case_is_requestable_and_a_tiny_budget_ends_with_a_verified_record_or_its_reason(graph):
    """paper001-gto-l1halo with 5 DE rows: the omega search and the spiral run on the
    evaluators; the run ends with a record that re-propagates (spiral included) or with the
    reason it did not converge."""
    resp = graph.request("search.population=5", "search.generations=0", "search.candidates=1",
                         "search.restarts=0", problem="paper001-gto-l1halo")
    assert resp.accepted, resp.error
    st, res = graph.wait_result(resp.run_id, timeout=900)
    assert st.state == "done"
    if res.status == M.TransferResult.STATUS_NOT_CONVERGED:
        assert res.error, "a run that did not converge says why"
        return
    assert res.status == M.TransferResult.STATUS_SUCCESS, res.error
    rec = json.loads(res.solution_json)
    assert rec["departure"]["type"] == "gto" and rec["spiral"]["duration"] > 0
    from cr3bp_reference import ref_propagate_legs, ref_spiral
    s_end = ref_spiral(rec, rec["spiral"]["duration"])       # the spiral ends where the leg starts
    assert np.max(np.abs(s_end[:6] - np.array(rec["legs"][0]["x0"][:6]))) < 1e-8
    y, sw, node_gap = ref_propagate_legs(rec)
    assert node_gap < 1e-8
    xf = ref_halo_state(rec, rec["arrival"]["tau_h"])
    assert np.max(np.abs(y[0:3] - xf[0:3])) < 1e-7 and abs(y[13]) < 1e-7
    assert y[6] == pytest.approx(rec["m_f_kg"], abs=1e-6)


def _edit(path, value):
    def f(d):
        node = d["definition"]
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return f


@pytest.mark.parametrize("edit, expect", [
    (_edit(["departure", "libration_point"], "L7"), "unknown libration point"),
    (_edit(["arrival", "az_km"], -100.0), "definition.arrival"),
    (_edit(["arrival", "az_km"], 40000.0), "definition.arrival.az_km"),
    (_edit(["tof_days"], [35.0, 5.0]), "definition.tof_days"),
    (_edit(["spacecraft", "thrust_n"], float("nan")), "definition.spacecraft.thrust_n"),
    (_edit(["tau_h2_bounds"], [1.0, float("nan")]), "definition.tau_h2_bounds"),
    (_edit(["type"], "spiral"), "definition.type"),
    (lambda d: d.__setitem__("method", "ihm"), "method"),
    (lambda d: d["search"].__setitem__("nlp_radius", 0.0), "search.nlp_radius"),
    (lambda d: d["search"].__setitem__("nlp_halvings", -1), "search.nlp_halvings"),
])
def test_bad_cr3bp_definitions_are_rejected_naming_the_field(graph, edit, expect):
    d = copy.deepcopy(_user_problem())
    d["name"] = d["definition"]["name"] = "user-bad"
    edit(d)
    r = _define(graph, d)
    assert not r.ok and expect in r.error, r.error


@pytest.mark.parametrize("field, value, expect", [
    ("perigee_altitude_km", 0.0, "greater than 0"),
    ("perigee_altitude_km", -500.0, "greater than 0"),
    ("apogee_radius_km", 6000.0, "inside the Earth"),
    ("omega", 9.0, "less than or equal to 6.28318"),
])
def test_bad_gto_departures_are_rejected_naming_the_field(graph, field, value, expect):
    d = catalogue.builtin("paper001-gto-l1halo").to_dict()
    d["name"] = d["definition"]["name"] = "user-gto-bad"
    d["definition"]["departure"][field] = value
    r = _define(graph, d)
    assert not r.ok and f"definition.departure.{field}" in r.error and expect in r.error, \
        r.error


def test_circular_radius_inside_the_earth_is_rejected(graph):
    d = catalogue.builtin("paper001-circular-l1halo").to_dict()
    d["name"] = d["definition"]["name"] = "user-circ-bad"
    d["definition"]["r0_km"] = 5000.0
    r = _define(graph, d)
    assert not r.ok and "definition.r0_km" in r.error and "inside the Earth" in r.error, r.error


def _kick_problem():
    """A user-defined circular -> L1 halo problem with the initial kick Delta v0 on (section
    5.4.1; chi of length 8) in a small box at r0 250 000 km (~2 revolutions)."""
    d = catalogue.builtin("paper001-circular-l1halo").to_dict()
    d["name"] = d["definition"]["name"] = "user-circ-kick"
    d["definition"].update(r0_km=250000.0, tof_days=[19.0, 21.0], omega_bounds=[-0.1, 0.1],
                           inc_bounds=[-0.05, 0.05], theta_bounds=[1.9, 2.1],
                           tau_h_bounds=[0.3, 0.4], dv0_bounds_km_s=[0.0, 0.06])
    d["search"].update(population=5, generations=0, nlp_rounds=1, nlp_iterations=3,
                       candidates=1)
    return d


def test_circular_problem_with_a_kick_is_defined_and_requestable(graph):
    """Defined and solved with a tiny budget (5 DE rows): success, and the record's departure
    carries the kick, which the reference of test_cr3bp_transfer verifies with the rest."""
    d = _kick_problem()
    r = _define(graph, d)
    assert r.ok, r.error
    assert rosutil.wait_until(lambda: d["name"] in graph.call(
        S.ListProblems, "/orbit_opt/list_problems", S.ListProblems.Request()).names, 20)
    resp = graph.request(problem=d["name"])
    assert resp.accepted, resp.error
    st, res = graph.wait_result(resp.run_id, timeout=600)
    assert st.state == "done"
    # measured 2026-12-15: success, 1487.7462 kg with a 25.7 m/s kick (deterministic rows)
    assert res.status == M.TransferResult.STATUS_SUCCESS, res.error
    rec = json.loads(res.solution_json)
    assert list(rec["chi"])[5:] == ["dv0_km_s", "alpha0", "delta0"]
    assert 0.0 <= rec["departure"]["dv0_km_s"] <= 0.06
    assert rec["legs"][0]["x0"][:6] == rec["departure"]["state"]
    check_stored(rec)


@pytest.mark.parametrize("value", [[-0.1, 0.2], [0.3, 0.1], [0.0, 9.0]])
def test_bad_kick_bounds_are_rejected_naming_the_field(graph, value):
    d = _kick_problem()
    d["name"] = d["definition"]["name"] = "user-circ-kick-bad"
    d["definition"]["dv0_bounds_km_s"] = value
    r = _define(graph, d)
    assert not r.ok and "definition.dv0_bounds_km_s" in r.error, r.error


@pytest.mark.parametrize("value, ok", [([0.0, 0.06], True), ([-0.1, 0.2], False),
                                       ([0.3, 0.1], False), ([0.0, 9.0], False)])
def test_gto_kick_bounds_through_define_problem(graph, value, ok):
    """The GTO case's optional perigee kick (sections 5.4.1-5.4.2) through DefineProblem:
    accepted bounds define the problem (validate only: its step 1 is not run here), bad
    ones are rejected naming definition.dv0_bounds_km_s. The kick searched by step 1 fixes
    omega, so omega leaves chi here; with omega in chi a searched kick is refused, naming
    definition.omega_in_chi."""
    d = catalogue.builtin("paper001-gto-l1halo").to_dict()
    d["name"] = d["definition"]["name"] = "user-gto-kick"
    d["definition"]["dv0_bounds_km_s"] = value
    if ok:
        m = M.TransferProblem(name=d["name"], dynamics="cr3bp", definition_json=json.dumps(d))
        r = graph.call(S.DefineProblem, "/orbit_opt/define_problem",
                       S.DefineProblem.Request(problem=m, validate_only=True))
        assert not r.ok and "definition.omega_in_chi" in r.error, r.error
    d["definition"]["omega_in_chi"] = False
    m = M.TransferProblem(name=d["name"], dynamics="cr3bp", definition_json=json.dumps(d))
    r = graph.call(S.DefineProblem, "/orbit_opt/define_problem",
                   S.DefineProblem.Request(problem=m, validate_only=True))
    if ok:
        assert r.ok, r.error
    else:
        assert not r.ok and "definition.dv0_bounds_km_s" in r.error, r.error
