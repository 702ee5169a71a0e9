"""Helpers for tests that start real nodes as subprocesses on a private ROS domain."""
from __future__ import annotations

import os
import signal
import subprocess
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INSTALL = os.path.join(ROOT, "ros_ws", "install")
LIBEXEC = os.path.join(INSTALL, "orbit_opt_nodes", "lib", "orbit_opt_nodes")

# One private domain per test session, so parallel runs never see each other's graphs.
DOMAIN_ID = str(100 + os.getpid() % 100)


def ros_env(extra: dict | None = None) -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = DOMAIN_ID
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    if extra:
        env.update(extra)
    return env


# The test process itself joins the same private domain.
os.environ["ROS_DOMAIN_ID"] = DOMAIN_ID
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def start_node(executable: str, *args: str, log_path: str | None = None, env=None):
    exe = os.path.join(LIBEXEC, executable)
    out = open(log_path, "w") if log_path else subprocess.DEVNULL
    return subprocess.Popen([exe, *args], env=ros_env(env), stdout=out, stderr=subprocess.STDOUT,
                            start_new_session=True)


def stop(proc, sig=signal.SIGINT, timeout=10.0) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)
    return proc.returncode


def call(node, client, request, timeout=30.0):
    import rclpy
    if not client.wait_for_service(timeout_sec=timeout):
        raise TimeoutError(f"service {client.srv_name} not available")
    fut = client.call_async(request)
    rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
    if not fut.done():
        raise TimeoutError(f"no reply from {client.srv_name}")
    return fut.result()


def wait_until(pred, timeout=30.0, step=0.1):
    end = time.time() + timeout
    while time.time() < end:
        if pred():
            return True
        time.sleep(step)
    return False
