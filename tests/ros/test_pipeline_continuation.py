"""Issue 10: method=continuation through real processes: service and action, progress
messages, 1 vs 2 evaluators identical, an evaluator killed mid-family, cancel mid-family,
bad method names, and the full route to the best known global extremal."""
import os
import signal
import time

import pytest
import rclpy
from rclpy.action import ActionClient

from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S
from orbit_opt_msgs.action import SolveTransfer

import rosutil
from rosutil import CONT_SHORT

PROBLEM = "paper000-reference"


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    g = rosutil.Graph.pipeline(tmp_path_factory.mktemp("continuation"), "batch_timeout_s:=4.0",
                               "candidate_refine_timeout_s:=120.0")
    yield g
    g.close()


def _same(a, b):
    assert list(a.parameters) == list(b.parameters)
    assert (a.j_mod, a.x7f, a.tf_s, a.error) == (b.j_mod, b.x7f, b.tf_s, b.error)


def _spin(g, seconds):
    end = time.time() + seconds
    while time.time() < end:
        rclpy.spin_once(g.node, timeout_sec=0.05)


@pytest.fixture(scope="module")
def reference(graph):
    resp = graph.request(*CONT_SHORT, problem=PROBLEM)
    assert resp.accepted, resp.error
    st, res = graph.wait_result(resp.run_id, timeout=600)
    assert st.state == "done"
    _spin(graph, 1.0)
    return resp.run_id, res


def test_service_request_runs_the_route_and_publishes_progress(graph, reference):
    run_id, r = reference
    assert r.method == "continuation"
    # 40 family points end far below H = 0: not converged, said why, best window point given
    assert r.status == M.TransferResult.STATUS_NOT_CONVERGED
    assert "no free-time extremal" in r.error and "max points" in r.error
    assert len(r.parameters) == 8 and 10000.0 <= r.tf_s <= 25000.0 and 0.0 < r.x7f < 0.2
    assert r.evaluations == 100 + 8
    prog = [m for m in graph.progress if m.run_id == run_id]
    stages = {m.stage for m in prog}
    assert {"multistart", "min_time", "family"} <= stages
    fam = [m for m in prog if m.stage == "family"]
    assert {m.job for m in fam} == {0, 1}            # one family per min-time start
    assert len({m.source for m in fam}) == 2          # ... each on an evaluator
    assert len(fam) == 2 * 40
    v = dict(zip(fam[0].names, fam[0].values))
    assert {"tf_s", "x7f", "H", "switches"} <= set(v) and v["H"] < 0


def test_action_request_gives_progress_feedback_and_the_same_result(graph, reference):
    client = ActionClient(graph.node, SolveTransfer, "/orbit_opt/solve_transfer")
    assert client.wait_for_server(timeout_sec=30)
    feedback = []
    goal = SolveTransfer.Goal(problem_name=PROBLEM, overrides=CONT_SHORT)
    fut = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback))
    rclpy.spin_until_future_complete(graph.node, fut, timeout_sec=30)
    handle = fut.result()
    assert handle.accepted
    rfut = handle.get_result_async()
    rclpy.spin_until_future_complete(graph.node, rfut, timeout_sec=600)
    _same(rfut.result().result.result, reference[1])
    assert any(f.progress.stage == "min_time" for f in feedback)


def test_one_evaluator_gives_the_identical_result(graph, reference):
    graph.stop("evaluator_2")
    try:
        resp = graph.request(*CONT_SHORT, problem=PROBLEM)
        _, res = graph.wait_result(resp.run_id, timeout=600)
        _same(res, reference[1])
    finally:
        graph.start_evaluator("evaluator_2")


def test_evaluator_killed_mid_family_gives_the_identical_result(graph, reference):
    graph.stop("evaluator_1")
    graph.stop("evaluator_2")
    # it holds each answer 8 s after computing it, so it is killed while it holds a family job
    # even when the machine is slow to deliver the progress messages
    graph.start_evaluator("evaluator_doomed", "-p", "delay_s:=8.0")
    try:
        resp = graph.request(*CONT_SHORT, problem=PROBLEM)
        assert resp.accepted
        # "refining": the family jobs went out, the first to the only evaluator there is
        assert rosutil.wait_until(
            lambda: graph.status(resp.run_id).runs[0].state == "refining", 300, step=0.2)
        os.killpg(graph.procs.pop("evaluator_doomed").pid, signal.SIGKILL)
        # a SIGKILLed node leaves the DDS graph when its lease runs out (Fast DDS: ~20 s)
        states = set()
        end = time.time() + 90
        while time.time() < end and "waiting_for_evaluators" not in states:
            states.add(graph.status(resp.run_id).runs[0].state)
            time.sleep(0.2)
        assert "waiting_for_evaluators" in states
        graph.start_evaluator("evaluator_1")
        _, res = graph.wait_result(resp.run_id, timeout=600)
        _same(res, reference[1])
    finally:
        if "evaluator_1" not in graph.procs:
            graph.start_evaluator("evaluator_1")
        graph.start_evaluator("evaluator_2")


def test_cancel_mid_family_stops_the_run_and_frees_the_evaluators(graph, reference):
    resp = graph.request("method=continuation", problem="paper000-global")
    assert resp.accepted
    # "refining": the family jobs are on the evaluators (each traces ~300 points, ~40 s)
    assert rosutil.wait_until(
        lambda: graph.status(resp.run_id).runs[0].state == "refining", 600, step=0.5)
    time.sleep(3.0)
    c = graph.call(S.CancelRun, "/orbit_opt/cancel", S.CancelRun.Request(run_id=resp.run_id))
    assert c.ok
    st, res = graph.wait_result(resp.run_id, timeout=30)
    assert st.state == "cancelled" and res.status == M.TransferResult.STATUS_CANCELLED
    # the evaluators drop the cancelled family at its next point (and say so), so the next run
    # is not held up by traces nobody waits for
    logs = lambda: "".join((graph.tmp / f"{n}.log").read_text()   # noqa: E731
                           for n in ("evaluator_1", "evaluator_2"))
    assert rosutil.wait_until(lambda: f"run {resp.run_id} ended" in logs(), 60)
    again = graph.request(*CONT_SHORT, problem=PROBLEM)
    _, res2 = graph.wait_result(again.run_id, timeout=600)
    _same(res2, reference[1])


@pytest.mark.parametrize("overrides, expect", [
    (["method=newton"], "method"),
    (["method=continuation", "continuation.starts=0"], "continuation.starts"),
    (["continuation.multistart_solves=5000"], "continuation.multistart_solves"),
])
def test_bad_method_settings_are_rejected_naming_the_field(graph, overrides, expect):
    resp = graph.request(*overrides)
    assert not resp.accepted and expect in resp.error


def test_full_route_gives_the_best_known_global_extremal(graph):
    """method=auto (the default) on the default problem: the pipeline's answer is the stored
    global extremal (x7f 0.19447), verified."""
    resp = graph.request()
    assert resp.accepted
    st, r = graph.wait_result(resp.run_id, timeout=900)
    assert r.status == M.TransferResult.STATUS_SUCCESS, r.error
    assert r.method == "continuation"
    assert r.x7f >= 0.1944 and max(abs(x) for x in r.residuals) <= 1e-10
    assert r.powered_arcs == 4 and 38000.0 < r.tf_s < 39000.0
