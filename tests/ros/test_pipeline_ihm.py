"""Issue 4: the ROS pipeline as real processes: requests, action, determinism, faults, errors."""
import os
import signal
import subprocess
import time

import pytest
import rclpy
from rclpy.action import ActionClient

from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S
from orbit_opt_msgs.action import SolveTransfer

import rosutil
from paths import SUPPORT
from rosutil import SHORT


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    g = rosutil.Graph.pipeline(tmp_path_factory.mktemp("pipeline"), "batch_timeout_s:=4.0", "max_population:=400",
                               "candidate_refine_timeout_s:=30.0")
    yield g
    g.close()


def _same(a: M.TransferResult, b: M.TransferResult):
    assert list(a.parameters) == list(b.parameters)
    assert a.j_mod == b.j_mod and a.x7f == b.x7f and a.tf_s == b.tf_s
    assert a.evaluations == b.evaluations


@pytest.fixture(scope="module")
def reference(graph):
    """The short run with two evaluators: every other run with the same seed must equal it."""
    resp = graph.request(*SHORT)
    assert resp.accepted, resp.error
    st, res = graph.wait_result(resp.run_id)
    assert st.state == "done"
    return res


def test_service_request_returns_valid_result(graph, reference):
    r = reference
    assert r.status in (M.TransferResult.STATUS_SUCCESS, M.TransferResult.STATUS_NOT_CONVERGED)
    assert r.problem == "paper000-global"
    assert len(r.parameters) == 8 and list(r.parameter_names)[-1] == "tf_s"
    assert 20000.0 <= r.tf_s <= 40000.0
    assert 0.0 < r.x7f <= 1.0
    assert r.evaluations == 16 + 4 * 15
    assert len(r.residuals) == 7 and r.j_mod > 0
    assert len(r.trajectory.t_s) > 10
    assert len(r.trajectory.states) == 7 * len(r.trajectory.t_s)
    assert r.trajectory.arcs and r.trajectory.arcs[-1].t_end_s == pytest.approx(r.tf_s)
    # latched result topic carries the same message
    assert rosutil.wait_until(lambda: (rclpy.spin_once(graph.node, timeout_sec=0.1) or
                                       any(m.run_id == r.run_id for m in graph.results)), 10)


def test_action_request_gives_feedback_and_result(graph, reference):
    client = ActionClient(graph.node, SolveTransfer, "/orbit_opt/solve_transfer")
    assert client.wait_for_server(timeout_sec=30)
    feedback = []
    goal = SolveTransfer.Goal(problem_name="paper000-global", overrides=SHORT)
    fut = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback))
    rclpy.spin_until_future_complete(graph.node, fut, timeout_sec=30)
    handle = fut.result()
    assert handle.accepted
    rfut = handle.get_result_async()
    rclpy.spin_until_future_complete(graph.node, rfut, timeout_sec=300)
    result = rfut.result().result.result
    _same(result, reference)
    gens = [f.convergence.generation for f in feedback]
    assert gens and max(gens) == 4
    assert all(f.convergence.best_j_mod <= f.convergence.median_j_mod for f in feedback)


def test_one_evaluator_gives_the_identical_result(graph, reference):
    graph.stop("evaluator_2")
    try:
        resp = graph.request(*SHORT)
        assert resp.accepted
        _, res = graph.wait_result(resp.run_id)
        _same(res, reference)
    finally:
        graph.start_evaluator("evaluator_2")


def test_killed_evaluator_mid_run_still_gives_the_identical_result(graph, reference):
    graph.start_evaluator("evaluator_slow", "-p", "delay_s:=1.5")
    resp = graph.request(*SHORT)
    assert resp.accepted
    time.sleep(2.0)     # the slow evaluator holds a chunk now
    os.killpg(graph.procs.pop("evaluator_slow").pid, signal.SIGKILL)
    st, res = graph.wait_result(resp.run_id)
    assert st.state == "done"
    _same(res, reference)


def test_rogue_evaluator_cannot_change_the_result(graph, reference):
    """An evaluator that halves every cost it reports: the audit catches it, the manager
    drops it and evaluates its rows again elsewhere, and the result is the honest one."""
    import sys
    from diagnostic_msgs.msg import DiagnosticArray
    diags = []
    sub = graph.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 50)
    log = open(graph.tmp / "evaluator_rogue.log", "w")
    graph.procs["evaluator_rogue"] = subprocess.Popen(
        [sys.executable, os.path.join(SUPPORT, "rogue_evaluator.py"),
         "--ros-args", "-r", "__node:=evaluator_rogue"], env=rosutil.ros_env(), stdout=log,
        stderr=subprocess.STDOUT, start_new_session=True)
    try:
        def manager_says(key):
            rclpy.spin_once(graph.node, timeout_sec=0.1)
            return any(s.name == "orbit_opt: de_manager" and
                       "evaluator_rogue" in {kv.key: kv.value for kv in s.values}[key].split()
                       for d in diags[-20:] for s in d.status)
        # the manager counts it as reachable: it gets rows from generation 0
        assert rosutil.wait_until(lambda: manager_says("evaluators"), 60)
        resp = graph.request(*SHORT)
        assert resp.accepted
        st, res = graph.wait_result(resp.run_id)
        assert st.state == "done"
        _same(res, reference)
        assert rosutil.wait_until(lambda: manager_says("evaluators_dropped"), 10)
        assert "dropped" in (graph.tmp / "de_manager.log").read_text()
    finally:
        graph.stop("evaluator_rogue")
        graph.node.destroy_subscription(sub)


@pytest.mark.parametrize("problem, overrides, expect", [
    ("no-such-problem", [], "unknown problem"),
    ("paper000-global", ["de.cr=1.5"], "de.cr"),
    ("paper000-global", ["de.population=1500"], "de.population"),
    ("paper000-global", ["de.population=3"], "de.population"),
    ("paper000-global", ["bounds.tf_s=40000,20000"], "bounds.tf_s"),
    ("paper000-global", ["spacecraft.max_thrust_n=-5"], "spacecraft.max_thrust_n"),
    ("paper000-global", ["de.nonsense=1"], "nonsense"),
    ("paper000-global", ["de.max_generations=abc"], "de.max_generations"),
])
def test_bad_requests_get_errors_and_graph_keeps_serving(graph, problem, overrides, expect):
    resp = graph.request(*overrides, problem=problem)
    assert not resp.accepted
    assert expect in resp.error
    assert graph.call(S.ListProblems, "/orbit_opt/list_problems", S.ListProblems.Request()).names


def test_malformed_problem_message_is_rejected(graph):
    m = M.TransferProblem(name="broken")     # all zeros: a = 0 km, no thrust, no bounds
    r = graph.call(S.RequestTransfer, "/orbit_opt/request_transfer",
                   S.RequestTransfer.Request(problem=m))
    assert not r.accepted and r.error


def test_unknown_run_id(graph):
    assert not graph.status("deadbeef").found
    r = graph.call(S.CancelRun, "/orbit_opt/cancel", S.CancelRun.Request(run_id="deadbeef"))
    assert not r.ok and "unknown run id" in r.error


def test_a_problem_defined_a_moment_ago_can_be_requested_at_once(graph):
    """define_problem, then request_transfer with no pause: the manager must not answer
    "unknown problem" because the catalogue topic has not reached it yet (CI saw this)."""
    from orbit_opt import catalogue
    from orbit_opt_nodes import convert
    for k in range(3):
        p = catalogue.builtin("paper000-global").to_dict()
        p["name"] = f"user-defined-then-requested-{k}"
        from orbit_opt.equinoctial.problem import problem_from_dict
        m = convert.problem_to_msg(problem_from_dict(p))
        assert graph.call(S.DefineProblem, "/orbit_opt/define_problem",
                          S.DefineProblem.Request(problem=m)).ok
        r = graph.request(*SHORT, problem=p["name"])
        assert r.accepted, r.error
        assert graph.wait_result(r.run_id)[0].state == "done"


def test_a_resent_request_token_returns_the_same_run(graph):
    """A client that lost a reply sends the request again with the same token: the manager
    answers with the run it already started, and starts no second one."""
    req = S.RequestTransfer.Request(problem_name="paper000-global", overrides=list(SHORT),
                                    request_token="test-token-resent")
    a = graph.call(S.RequestTransfer, "/orbit_opt/request_transfer", req)
    b = graph.call(S.RequestTransfer, "/orbit_opt/request_transfer", req)
    assert a.accepted and b.accepted and a.run_id == b.run_id
    other = graph.call(S.RequestTransfer, "/orbit_opt/request_transfer",
                       S.RequestTransfer.Request(problem_name="paper000-global",
                                                 overrides=list(SHORT), request_token="another"))
    assert other.run_id != a.run_id
    assert graph.wait_result(a.run_id)[0].state == "done"
    assert graph.wait_result(other.run_id)[0].state == "done"


def test_cancel_stops_a_run(graph):
    resp = graph.request("method=ihm", "de.population=16", "de.max_generations=100000", "de.seed=3",
                         "refinement.candidates=1")
    assert resp.accepted
    assert rosutil.wait_until(lambda: graph.status(resp.run_id).runs[0].generation >= 2, 120)
    c = graph.call(S.CancelRun, "/orbit_opt/cancel", S.CancelRun.Request(run_id=resp.run_id))
    assert c.ok
    st, res = graph.wait_result(resp.run_id, timeout=30)
    assert st.state == "cancelled"
    assert res.status == M.TransferResult.STATUS_CANCELLED
    # and the graph serves the next run
    again = graph.request(*SHORT)
    assert again.accepted
    _, res2 = graph.wait_result(again.run_id)
    assert res2.status in (0, 1)


def _procs_with_tag(tag):
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/environ", "rb") as fh:
                if f"ORBIT_OPT_TEST_TAG={tag}".encode() in fh.read():
                    found.append(int(pid))
        except OSError:
            pass
    return found


@pytest.mark.parametrize("sig", ["INT", "TERM"])
def test_orbit_opt_up_in_background_stops_on_signal(tmp_path, sig):
    tag = f"up-{sig}-{os.getpid()}"
    cli = os.path.join(rosutil.LIBEXEC, "orbit-opt")
    # a non-interactive bash starts background jobs with SIGINT ignored
    script = (f"{cli} up --evaluators 2 --log-dir {tmp_path} > {tmp_path}/up.out 2>&1 &\n"
              f"pid=$!\nfor i in $(seq 100); do grep -q started {tmp_path}/up.out && break; "
              f"sleep 0.1; done\nsleep 3\nkill -{sig} $pid\nwait $pid\necho exit=$?\n")
    env = rosutil.ros_env({"ORBIT_OPT_TEST_TAG": tag})
    t0 = time.time()
    out = subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True,
                         timeout=60)
    assert "exit=0" in out.stdout, (out.stdout, out.stderr, (tmp_path / "up.out").read_text())
    assert time.time() - t0 < 30
    assert "all nodes stopped" in (tmp_path / "up.out").read_text()
    time.sleep(0.5)
    assert _procs_with_tag(tag) == []
