"""Issue 10: every node exits 0 on SIGINT right after a solve, every time, and the run's log
is complete. (rclpy can raise RCLError "failed to initialize wait set: the given context is
not valid" when SIGINT shuts the context down under a spinning executor; common.spin_node
treats that as the requested stop.) `orbit-opt up` stops its children with SIGINT and exits
non-zero if any of them did not exit 0."""
import json

import pytest
import os
import signal
import subprocess
import time

import rosutil
from rosutil import SHORT

from orbit_opt_nodes.runlog import read_messages

CYCLES = 6


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def _kill_tree(up):
    """A failed cycle must not leave nodes serving the test domain (they would answer the next
    tests' requests): `up` and every child it started."""
    if up.poll() is None:
        for pid in _children(up.pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        os.killpg(up.pid, signal.SIGKILL)
        up.wait(10)


def test_sigint_right_after_a_solve_exits_cleanly_every_time(tmp_path):
    cli = os.path.join(rosutil.LIBEXEC, "orbit-opt")
    env = rosutil.ros_env()
    for k in range(CYCLES):
        runs, logs = tmp_path / f"runs{k}", tmp_path / f"logs{k}"
        up = subprocess.Popen([cli, "up", "--evaluators", "1", "--record", str(runs),
                               "--log-dir", str(logs)], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            req = [cli, "request", "paper000-global", "--json", "--service-timeout", "90"]
            for o in SHORT:
                req += ["--set", o]
            out = subprocess.run(req, env=env, capture_output=True, text=True, timeout=300)
            res = json.loads(out.stdout.strip().splitlines()[-1])
            assert res["status"] in ("success", "not_converged"), out.stderr
            up.send_signal(signal.SIGINT)     # at once, while the nodes still spin
            text, _ = up.communicate(timeout=60)
        finally:
            _kill_tree(up)
        if up.returncode != 0:   # the whole text: which child, and its log
            pytest.fail(f"cycle {k}: orbit-opt up exited {up.returncode}\n{text}\n" + "\n".join(
                f"== {f.name}\n{f.read_text()[-3000:]}" for f in sorted(logs.iterdir())))
        assert "non-zero exit" not in text
        assert res["log_file"] == os.path.join(str(runs), f"{res['run_id']}.mcap")
        msgs = list(read_messages(res["log_file"]))
        topics = [m[0] for m in msgs]
        assert topics.count("/orbit_opt/result") == 1 and "/orbit_opt/convergence" in topics
        time.sleep(0.5)


def test_a_stuck_node_can_be_asked_for_its_stacks_and_still_exits_0(tmp_path):
    """`orbit-opt up` sends SIGUSR1 to a node that outlives SIGINT's grace: every thread's
    Python stack must land in the node's log (faulthandler, a C-level handler, so it works
    while the main thread waits inside rcl), and the node must still stop cleanly after."""
    log = tmp_path / "refiner.log"
    proc = rosutil.start_node("refiner", log_path=str(log))
    try:
        deadline = time.time() + 60
        while "ready" not in log.read_text() and time.time() < deadline:
            time.sleep(0.2)
        assert "ready" in log.read_text()
        proc.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
        assert proc.poll() is None, "SIGUSR1 must not stop the node"
        assert rosutil.stop(proc) == 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = log.read_text()
    assert "most recent call first" in text and "spin_node" in text, text


def test_nodes_stop_when_up_is_killed(tmp_path):
    """SIGKILL to `orbit-opt up` (no chance to stop its children): every node it started
    gets SIGTERM from the kernel (PR_SET_PDEATHSIG) and exits, instead of serving on."""
    cli = os.path.join(rosutil.LIBEXEC, "orbit-opt")
    up = subprocess.Popen([cli, "up", "--evaluators", "1", "--no-record"], env=rosutil.ros_env(),
                          stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                          start_new_session=True)
    try:
        assert rosutil.wait_until(lambda: len(_children(up.pid)) == 4, timeout=30)
        kids = _children(up.pid)
        time.sleep(3.0)                 # the nodes are past their imports, spinning
        os.kill(up.pid, signal.SIGKILL)
        up.wait(10)

        def alive(pid):
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return False
            with open(f"/proc/{pid}/stat") as f:   # a zombie (ended, not reaped) is gone too
                return f.read().split(")")[-1].split()[0] != "Z"

        assert rosutil.wait_until(lambda: not any(alive(p) for p in kids), timeout=30), \
            [p for p in kids if alive(p)]
    finally:
        _kill_tree(up)
