"""Names, QoS profiles and the node main() idiom shared by every node."""
from __future__ import annotations

import hashlib

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NS = "/orbit_opt"
EVALUATOR_PREFIX = f"{NS}/evaluators/"
EVALUATE_SERVICE = "evaluate_batch"
REFINE_SERVICE = "refine"

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    durability=DurabilityPolicy.VOLATILE, reliability=ReliabilityPolicy.RELIABLE)


def guarded(what: str):
    """Service handler decorator: a ProblemError becomes ok=False with its message (naming the
    field), any other exception ok=False with "<what>: <exc>", so one bad request never takes
    a node down. The handler fills resp and sets resp.ok itself on success."""
    from functools import wraps

    from orbit_opt.problems import ProblemError

    def deco(handler):
        @wraps(handler)
        def run(self, req, resp):
            try:
                return handler(self, req, resp)
            except ProblemError as exc:
                resp.ok, resp.error = False, str(exc)
            except Exception as exc:
                resp.ok, resp.error = False, f"{what}: {exc}"
            return resp
        return run
    return deco


def problem_key(problem_json: str) -> str:
    return hashlib.sha256(problem_json.encode()).hexdigest()[:16]


def evaluator_service(name: str, suffix: str = EVALUATE_SERVICE) -> str:
    return f"{EVALUATOR_PREFIX}{name}/{suffix}"


def spin_node(make_node, args=None, threads: int = 1) -> None:
    """rclpy.init, build, spin until SIGINT/SIGTERM, clean shutdown (exit code 0)."""
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        if threads > 1:
            ex = MultiThreadedExecutor(num_threads=threads)
            ex.add_node(node)
            ex.spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
