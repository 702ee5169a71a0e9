"""Issue 24: a request's time budget (RequestTransfer.time_budget_s, the action goal's, and
`orbit-opt request --timeout`) ends the run as not_converged with the best point found so
far and the reason, never silence, for each kind of route; a bad budget is refused naming the
field. (Behaviour only: no wall-clock figure is asserted.)"""
import json
import os
import subprocess

import pytest
import rclpy
import rosutil
from rclpy.action import ActionClient

from orbit_opt import catalogue
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S
from orbit_opt_msgs.action import SolveTransfer

R = M.TransferResult
# far more work than the budget allows
LONG_IHM = ["method=ihm", "de.max_generations=100000", "de.stagnation_window=100000",
            "de.j_mod_tolerance=0", "de.population=32"]


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    g = rosutil.Graph.pipeline(tmp_path_factory.mktemp("budget"), "batch_timeout_s:=30.0")
    yield g
    g.close()


def _request(graph, problem, overrides, budget):
    resp = graph.call(S.RequestTransfer, "/orbit_opt/request_transfer", S.RequestTransfer.Request(
        problem_name=problem, overrides=overrides, time_budget_s=budget))
    assert resp.accepted, resp.error
    st, res = graph.wait_result(resp.run_id, timeout=300)
    return st, res


def test_a_de_run_ends_at_its_budget_with_its_best_row(graph):
    st, res = _request(graph, "paper000-global", LONG_IHM, 6.0)
    assert st.state == "done" and res.status == R.STATUS_NOT_CONVERGED
    assert res.error.startswith("time budget of 6 s reached"), res.error
    assert "best point" in res.error
    p = catalogue.builtin("paper000-global")
    assert list(res.parameter_names) == list(p.bounds) and len(res.parameters) == 8
    for x, (lo, hi) in zip(res.parameters, p.bounds.values()):
        assert lo <= x <= hi
    assert 0.0 < res.j_mod < 1e6
    # the row is re-evaluated: the point returned comes with its own t_f, x7f and residuals
    assert res.tf_s == res.parameters[7] and 0.0 < res.x7f <= 1.0
    assert len(res.residual_names) == len(res.residuals) > 0


def test_a_multistep_run_ends_at_its_budget_with_a_point_in_the_box(graph):
    st, res = _request(graph, "paper001-earth-mars",
                       ["search.generations=100000", "search.population=64"], 4.0)
    assert res.status == R.STATUS_NOT_CONVERGED and "time budget of 4 s" in res.error
    assert list(res.parameter_names)[:1] == ["t0_mjd2000"]
    t0, tof = res.parameters
    assert 4000.0 <= t0 <= 4300.0 and 200.0 <= tof <= 500.0


def test_the_action_honours_the_budget(graph):
    client = ActionClient(graph.node, SolveTransfer, "/orbit_opt/solve_transfer")
    assert client.wait_for_server(timeout_sec=30)
    fut = client.send_goal_async(SolveTransfer.Goal(problem_name="paper000-global",
                                                    overrides=LONG_IHM, time_budget_s=5.0))
    rclpy.spin_until_future_complete(graph.node, fut, timeout_sec=30)
    handle = fut.result()
    assert handle.accepted
    res_fut = handle.get_result_async()
    rclpy.spin_until_future_complete(graph.node, res_fut, timeout_sec=300)
    res = res_fut.result().result.result
    assert res.status == R.STATUS_NOT_CONVERGED and "time budget of 5 s" in res.error
    assert len(res.parameters) == 8


@pytest.mark.parametrize("budget", [-1.0, float("nan"), float("inf")])
def test_a_bad_budget_is_refused_naming_the_field(graph, budget):
    resp = graph.call(S.RequestTransfer, "/orbit_opt/request_transfer", S.RequestTransfer.Request(
        problem_name="paper000-global", time_budget_s=budget))
    assert not resp.accepted and resp.error.startswith("time_budget_s"), resp.error


def test_the_cli_timeout_is_the_run_s_budget(graph):
    cli = os.path.join(rosutil.LIBEXEC, "orbit-opt")
    args = [cli, "request", "paper000-global", "--timeout", "5", "--json"]
    for kv in LONG_IHM:
        args += ["--set", kv]
    p = subprocess.run(args, env=rosutil.ros_env(), capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout.strip().splitlines()[-1])
    assert d["status"] == "not_converged" and d["error"].startswith("time budget of 5 s")
    assert len(d["parameters"]) == 8
