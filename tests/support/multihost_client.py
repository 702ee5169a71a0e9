"""Runs inside hostA for test_multihost: one request, its run's states as they change, the
messages it saw per topic, and the result, each as a JSON line on stdout.

usage: multihost_client.py PROBLEM [OVERRIDE ...]
"""
import json
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S


def say(**kw):
    print(json.dumps({"t": time.time(), **kw}), flush=True)


def main():
    problem, overrides = sys.argv[1], sys.argv[2:]
    rclpy.init()
    node = rclpy.create_node("multihost_client")
    seen = {}
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)

    def count(topic, msg):
        per_run = seen.setdefault(msg.run_id, {})
        per_run[topic] = per_run.get(topic, 0) + 1

    # the manager's dispatch counters (lost, redispatched, ...), from its /diagnostics
    from diagnostic_msgs.msg import DiagnosticArray
    dispatch = {}

    def on_diag(arr):
        for st in arr.status:
            if st.name.endswith("de_manager"):
                last = {kv.key: kv.value for kv in st.values}
                dispatch.setdefault("first", last)
                dispatch["last"] = last

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    for topic, cls in (("/orbit_opt/convergence", M.Convergence), ("/orbit_opt/progress", M.Progress),
                       ("/orbit_opt/result", M.TransferResult), ("/orbit_opt/trajectory", M.Trajectory)):
        node.create_subscription(cls, topic, lambda m, t=topic: count(t, m), qos)

    def call(srv, name, req, timeout=120.0):
        cli = node.create_client(srv, name)
        if not cli.wait_for_service(timeout_sec=timeout):
            raise SystemExit(f"no {name}")
        fut = cli.call_async(req)
        rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
        return fut.result()

    end = time.time() + 5.0     # the counters before the run (published at about 1 Hz)
    while "first" not in dispatch and time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    resp = call(S.RequestTransfer, "/orbit_opt/request_transfer",
                S.RequestTransfer.Request(problem_name=problem, overrides=overrides))
    if not resp.accepted:
        say(error=resp.error)
        return 2
    run_id = resp.run_id
    say(run_id=run_id)
    last = None
    while True:
        g = call(S.GetResult, "/orbit_opt/get_result", S.GetResult.Request(run_id=run_id))
        st = g.runs[0]
        if (st.state, st.generation) != last:
            last = (st.state, st.generation)
            say(state=st.state, generation=st.generation)
        if st.state in ("done", "cancelled", "failed"):
            break
        end = time.time() + 0.2
        while time.time() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    end = time.time() + 3.0     # the last messages of the run
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    r = g.result
    say(result=dict(status=r.status, parameters=list(r.parameters), j_mod=r.j_mod, x7f=r.x7f,
                    tf_s=r.tf_s, evaluations=r.evaluations, wall_time_s=r.wall_time_s),
        seen=seen.get(run_id, {}), dispatch=dispatch)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
