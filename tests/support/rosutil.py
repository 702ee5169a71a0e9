"""Helpers for tests that start real nodes as subprocesses on a private ROS domain."""
from __future__ import annotations

import os
import signal
import subprocess
import time

import rclpy
from mcap.reader import make_reader
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S

from paths import INSTALL, ROOT  # noqa: F401 (ROOT: the tests' working directory)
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


def call(node, client, request, timeout=30.0, attempt_s=5.0):
    """common.call_resending; a RequestTransfer gets a request_token, so a resent request
    never starts a second run."""
    import uuid
    from orbit_opt_nodes import common
    if hasattr(request, "request_token") and not request.request_token:
        request.request_token = uuid.uuid4().hex
    return common.call_resending(node, client, request, timeout, attempt_s)


def wait_until(pred, timeout=30.0, step=0.1):
    end = time.time() + timeout
    while time.time() < end:
        if pred():
            return True
        time.sleep(step)
    return False


SHORT = ["method=ihm", "de.population=16", "de.max_generations=4", "de.seed=7",   # seed 7 leaves the plateau
         "refinement.nelder_mead_max_iterations=10", "refinement.candidates=2"]


# method=continuation with a small multistart and short families: the route's plumbing in a
# few seconds (on paper000-reference: not converged, the families stop after 40 points, far
# from H = 0, with their best point inside the window)
CONT_SHORT = ["method=continuation", "continuation.multistart_samples=100",
              "continuation.multistart_solves=8", "continuation.max_family_points=40"]


class Graph:
    def __init__(self, tmp):
        self.tmp = tmp
        self.procs = {}
        rclpy.init()
        self.node = rclpy.create_node("test_pipeline_client")
        self.results = []
        self.node.create_subscription(M.TransferResult, "/orbit_opt/result",
                                      self.results.append, 10)
        self.progress = []
        # transient local: the streams keep their last 100 messages, so a publisher this node
        # matches late (discovery on a loaded machine) still delivers a run's first points
        self.node.create_subscription(M.Progress, "/orbit_opt/progress", self.progress.append,
                                      STREAM_QOS(kept=True))
        # each evaluator's latest heartbeat: which requests it holds now
        from orbit_opt_nodes import common
        self.holding = {}
        self.node.create_subscription(
            M.EvaluatorStatus, common.STATUS_TOPIC,
            lambda m: self.holding.__setitem__(m.evaluator, list(m.holding)), common.HEARTBEAT)

    @classmethod
    def pipeline(cls, tmp, *manager_params, refiner=True, evaluators=("evaluator_1", "evaluator_2"),
                 runs_dir=None):
        """problem_server, de_manager (with `-p k:=v` params), refiner, evaluators, and first a
        recorder into runs_dir when given (flushing every 0.2 s); ready."""
        g = cls(tmp)
        g.runs_dir = runs_dir
        if runs_dir is not None:
            g.start("recorder", "recorder", "-p", f"output_dir:={runs_dir}", "-p", "flush_period_s:=0.2")
        g.start("problem_server", "problem_server")
        g.start("de_manager", "de_manager", *[a for kv in manager_params for a in ("-p", kv)])
        if refiner:
            g.start("refiner", "refiner")
        for name in evaluators:
            g.start_evaluator(name)
        assert wait_until(
            lambda: "/orbit_opt/request_transfer" in dict(g.node.get_service_names_and_types()), 60)
        return g

    def start(self, name, exe, *ros_args):
        if name in self.procs:   # never leak a live node under a reused name
            stop(self.procs.pop(name))
        args = ["--ros-args", *ros_args] if ros_args else []
        self.procs[name] = start_node(exe, *args, log_path=str(self.tmp / f"{name}.log"))
        return self.procs[name]

    def start_evaluator(self, name, *params):
        self.start(name, "evaluator", "-r", f"__node:={name}", *params)
        svc = f"/orbit_opt/evaluators/{name}/evaluate_batch"
        assert wait_until(lambda: svc in dict(self.node.get_service_names_and_types()), 60)

    def stop(self, name, sig=signal.SIGINT):
        return stop(self.procs.pop(name), sig)

    def call(self, srv, name, req, timeout=60.0):
        # one client per service: a new client must be discovered again before its reply
        # can be delivered
        clients = self.__dict__.setdefault("_clients", {})
        if (srv, name) not in clients:
            clients[(srv, name)] = self.node.create_client(srv, name)
        return call(self.node, clients[(srv, name)], req, timeout)

    def request(self, *overrides, problem="paper000-global"):
        return self.call(S.RequestTransfer, "/orbit_opt/request_transfer",
                         S.RequestTransfer.Request(problem_name=problem, overrides=list(overrides)))

    def status(self, run_id):
        return self.call(S.GetResult, "/orbit_opt/get_result", S.GetResult.Request(run_id=run_id))

    def wait_result(self, run_id, timeout=300.0):
        end = time.time() + timeout
        while time.time() < end:
            g = self.status(run_id)
            assert g.found, g.error
            if g.runs[0].state in ("done", "cancelled", "failed"):
                return g.runs[0], g.result
            time.sleep(0.3)
        raise TimeoutError(run_id)

    def solve(self, *overrides, problem="paper000-global", timeout=300.0):
        """Request a run and wait for it to end "done": (run id, TransferResult)."""
        resp = self.request(*overrides, problem=problem)
        assert resp.accepted, resp.error
        st, res = self.wait_result(resp.run_id, timeout=timeout)
        assert st.state == "done"
        return resp.run_id, res

    def spin_until(self, predicate, timeout):
        """Spin this test node (subscriptions update) until predicate() is truthy; its value."""
        end = time.time() + timeout
        while time.time() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)
            v = predicate()
            if v:
                return v
        raise TimeoutError("condition not met")

    def kill_evaluator_holding(self, run_id, stages, timeout=600.0):
        """SIGKILL (no goodbye) the evaluator that holds one of run_id's requests while the
        run's progress is in one of `stages`; start it again under its name. Its name."""
        def holder():
            if not any(m.run_id == run_id and m.stage in stages for m in self.progress):
                return None
            for name, keys in self.holding.items():
                if name in self.procs and any(k.startswith(run_id) for k in keys):
                    return name
            return None
        name = self.spin_until(holder, timeout)
        os.killpg(self.procs.pop(name).pid, signal.SIGKILL)
        self.holding.pop(name, None)
        self.start_evaluator(name)
        return name

    def result_after_killing_a_job_holder(self, problem, timeout):
        """Request `problem`, SIGKILL the evaluator holding one of its candidate jobs
        (continuation or NLP) and return the result, asserting the run ended done."""
        resp = self.request(problem=problem)
        assert resp.accepted, resp.error
        self.kill_evaluator_holding(resp.run_id, ("continuation", "nlp"))
        st, res = self.wait_result(resp.run_id, timeout=timeout)
        assert st.state == "done"
        return res

    def result_with_one_evaluator(self, problem, timeout):
        """The result of `problem` with evaluator_2 stopped (started again afterwards)."""
        self.stop("evaluator_2")
        try:
            resp = self.request(problem=problem)
            return self.wait_result(resp.run_id, timeout=timeout)[1]
        finally:
            self.start_evaluator("evaluator_2")

    def close(self):
        for name in list(self.procs):
            self.stop(name)
        self.node.destroy_node()
        rclpy.shutdown()




def STREAM_QOS(kept: bool = False):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if kept else DurabilityPolicy.VOLATILE)


def mcap_closed(path) -> bool:
    """Whether the MCAP file at path exists and has its summary (the recorder closed it)."""
    try:
        with open(path, "rb") as fh:
            return make_reader(fh).get_summary() is not None
    except Exception:
        return False
