"""Issue 11: paper 001's Earth-Mars case through real processes: the multistep strategy (DE over
chi on the evaluators, then energy -> continuation -> bang-bang -> NLP as jobs), progress,
the stored-solution keys in the result, 1 vs 2 evaluators identical, user-defined problems
and their errors."""
import json

import pytest

from orbit_opt import catalogue
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S
from orbit_opt_nodes import convert

import rosutil

PROBLEM = "paper001-earth-mars"


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    g = rosutil.Graph.pipeline(tmp_path_factory.mktemp("p001"), "batch_timeout_s:=30.0", refiner=False)
    yield g
    g.close()


@pytest.fixture(scope="module")
def reference(graph):
    return graph.solve(problem=PROBLEM, timeout=900)


def test_earth_mars_from_the_search_space_to_a_bang_bang_optimum(graph, reference):
    run_id, r = reference
    assert r.status == M.TransferResult.STATUS_SUCCESS, r.error
    assert r.method == "multistep"
    d = convert.result_to_dict(r)
    # the stored-solution keys, in kg / MJD2000
    for k in ("m_f_kg", "nodes", "legs", "switch_times_mjd2000", "spacecraft", "frame",
              "ephemeris", "mu_sun_km3_s2", "dynamics"):
        assert k in d, k
    assert d["dynamics"] == "two_body_cartesian" and d["legs"][0]["control"] == "bang_bang"
    # the paper prints 1295.04 kg at its own epochs; the free-epoch optimum is at least that
    assert d["m_f_kg"] > 1295.04
    t0, tof = r.parameters
    assert 4000.0 <= t0 <= 4300.0 and 200.0 <= tof <= 500.0
    assert len(d["switch_times_mjd2000"]) >= 2
    assert r.trajectory.frame == "sun_icrf" and len(r.trajectory.t_s) > 100
    stages = {m.stage for m in graph.progress if m.run_id == run_id}
    assert {"candidate", "continuation", "nlp"} <= stages


def test_an_evaluator_killed_during_the_candidate_jobs_gives_the_identical_result(graph, reference):
    """SIGKILL the evaluator computing a candidate's route + NLP job (no goodbye): the job is
    computed again elsewhere and the result is the fault-free one, digit for digit."""
    res = graph.result_after_killing_a_job_holder(PROBLEM, timeout=900)
    assert list(res.parameters) == list(reference[1].parameters)
    assert res.solution_json == reference[1].solution_json


def test_one_evaluator_gives_the_identical_result(graph, reference):
    res = graph.result_with_one_evaluator(PROBLEM, timeout=900)
    assert list(res.parameters) == list(reference[1].parameters)
    assert res.solution_json == reference[1].solution_json


def _define(graph, d):
    m = M.TransferProblem(name=d["name"], dynamics="two_body_cartesian",
                          definition_json=json.dumps(d))
    return graph.call(S.DefineProblem, "/orbit_opt/define_problem", S.DefineProblem.Request(problem=m))


def _user_problem():
    d = catalogue.builtin(PROBLEM).to_dict()
    d["name"] = d["definition"]["name"] = "user-earth-mars-04n"
    d["definition"]["spacecraft"]["thrust_n"] = 0.4
    return d


@pytest.mark.parametrize("edit, expect", [
    (lambda d: d["definition"]["nodes"][1].__setitem__("body", "vulcan"), "nodes[1].body"),
    (lambda d: d["definition"].__setitem__("t0_bounds_mjd2000", [80000, 80100]), "DE421"),
    (lambda d: d["definition"].__setitem__("t0_bounds_mjd2000", [4300, 4000]), "t0_bounds_mjd2000"),
    (lambda d: d["definition"].__setitem__("t0_bounds_mjd2000", [4000, 4000]), "empty interval"),
    (lambda d: d["definition"].__setitem__("tof_bounds_days", [[-10, 500]]), "tof_bounds_days[0]"),
    (lambda d: d["definition"]["nodes"][0].__setitem__("vinf_km_s", -1.0), "vinf_km_s"),
    (lambda d: d["definition"]["nodes"][0].__setitem__("type", "rendezvous"), "nodes[0].type"),
    (lambda d: d["definition"].__setitem__("t0_bounds_mjd2000", [float("nan"), 4300]), "t0_bounds_mjd2000"),
    (lambda d: d.__setitem__("method", "ihm"), "method"),
])
def test_bad_user_problems_are_rejected_naming_the_field(graph, edit, expect):
    d = _user_problem()
    edit(d)
    r = _define(graph, d)
    assert not r.ok and expect in r.error, r.error


def test_user_defined_problem_is_accepted_and_listed(graph):
    r = _define(graph, _user_problem())
    assert r.ok, r.error
    names = graph.call(S.ListProblems, "/orbit_opt/list_problems", S.ListProblems.Request()).names
    assert "user-earth-mars-04n" in names and PROBLEM in names
