"""A problem defined on a problem server the manager has not discovered yet, then requested at
once, is found (CI refused it: "unknown problem 'user-l1l2-box'"). Reproduced before the fix by
starting the problem server after the manager: 2 of 3 such requests were refused."""
import time

import pytest

from orbit_opt import catalogue
from orbit_opt.equinoctial.problem import problem_from_dict
from orbit_opt_msgs import srv as S
from orbit_opt_nodes import convert

import rosutil


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    g = rosutil.Graph(tmp_path_factory.mktemp("race"))
    # no evaluators: an accepted run only waits, and is cancelled
    g.start("de_manager", "de_manager", "-p", "catalogue_wait_s:=10.0")
    assert rosutil.wait_until(
        lambda: "/orbit_opt/request_transfer" in dict(g.node.get_service_names_and_types()), 60)
    yield g
    g.close()


def _define(graph, name):
    p = catalogue.builtin("paper000-global").to_dict()
    p["name"] = name
    m = convert.problem_to_msg(problem_from_dict(p))
    r = graph.call(S.DefineProblem, "/orbit_opt/define_problem", S.DefineProblem.Request(problem=m))
    assert r.ok, r.error


def test_a_problem_on_a_problem_server_started_a_moment_ago_is_found(graph):
    for k in range(3):
        # a new problem server each time: the manager has to discover it again
        graph.start("problem_server", "problem_server")
        try:
            name = f"defined-on-a-new-server-{k}"
            _define(graph, name)
            r = graph.request("de.population=8", "de.max_generations=1", problem=name)
            assert r.accepted, r.error
            c = graph.call(S.CancelRun, "/orbit_opt/cancel", S.CancelRun.Request(run_id=r.run_id))
            assert c.ok, c.error
        finally:
            assert graph.stop("problem_server") == 0
        time.sleep(0.5)


def test_an_unknown_name_is_refused_with_the_known_names(graph):
    graph.start("problem_server", "problem_server")
    try:
        _define(graph, "known-one")   # the server is up and matched by this client
        r = graph.request(problem="no-such-problem")
        assert not r.accepted
        assert "unknown problem 'no-such-problem'" in r.error and "paper000-global" in r.error
        # the manager keeps serving
        assert graph.request("de.population=8", "de.max_generations=1", problem="known-one").accepted
    finally:
        graph.stop("problem_server")
