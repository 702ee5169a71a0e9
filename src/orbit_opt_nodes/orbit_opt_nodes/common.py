"""Names, QoS profiles and the node main() idiom shared by every node."""
from __future__ import annotations

import faulthandler
import hashlib
import logging
import os
import sys

import rclpy
from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                              SingleThreadedExecutor)
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NS = "/orbit_opt"
EVALUATOR_PREFIX = f"{NS}/evaluators/"
EVALUATE_SERVICE = "evaluate_batch"
REFINE_SERVICE = "refine"
PROGRESS_TOPIC = f"{NS}/progress"
STATUS_TOPIC = f"{NS}/evaluator_status"
DIAGNOSTICS_TOPIC = "/diagnostics"

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
# The problem catalogue: only the latest one matters to a late joiner.
CATALOGUE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       reliability=ReliabilityPolicy.RELIABLE)
# Streams keep their last 100 messages for late joiners: a recorder (or a client) whose
# subscription matches after a short run has started still gets that run's first messages.
# Volatile subscribers stay compatible and see only live traffic.
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                    reliability=ReliabilityPolicy.RELIABLE)

# heartbeats: best effort, so one lost on a lossy link never holds back the next ones (a
# reliable keep-last-1 reader waits for the writer's GAP, up to a 3 s heartbeat period:
# measured as false "unreachable" at 10 % loss)
HEARTBEAT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       durability=DurabilityPolicy.VOLATILE,
                       reliability=ReliabilityPolicy.BEST_EFFORT)
# /diagnostics as diagnostic_updater publishes it
DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         durability=DurabilityPolicy.VOLATILE,
                         reliability=ReliabilityPolicy.RELIABLE)


def request_key(run_id: str, request_id: int) -> str:
    """How a request is named in EvaluatorStatus.holding."""
    return f"{run_id}/{int(request_id)}"


def diagnostic_status(name: str, level: str, message: str, values: dict, hardware_id: str = ""):
    """A diagnostic_msgs/DiagnosticStatus; level is "ok", "warn" or "error"."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    lv = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
          "error": DiagnosticStatus.ERROR}[level]
    return DiagnosticStatus(level=lv, name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])


def guarded(what: str):
    """Service handler decorator: a ProblemError becomes ok=False with its message (naming the
    field), any other exception ok=False with "<what>: <exc>", so one bad request never takes
    a node down. The handler fills resp and sets resp.ok itself on success."""
    from functools import wraps

    from orbit_opt.errors import ProblemError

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


def call_resending(node, client, request, timeout: float = 30.0, attempt_s: float = 5.0,
                   on_retry=None):
    """Call a service from a node that is not being spun elsewhere and wait for the reply,
    sending the request again every attempt_s until timeout: a server that has not yet
    matched our reply reader drops its reply ("failed to send response", measured in CI).
    Only idempotent requests may come here (a RequestTransfer carries a request_token).
    Raises TimeoutError naming the service."""
    import time
    if not client.wait_for_service(timeout_sec=timeout):
        raise TimeoutError(f"service {client.srv_name} not available")
    end = time.time() + timeout
    while True:
        fut = client.call_async(request)
        rclpy.spin_until_future_complete(node, fut,
                                         timeout_sec=max(0.1, min(attempt_s, end - time.time())))
        if fut.done():
            return fut.result()
        client.remove_pending_request(fut)
        if time.time() >= end:
            raise TimeoutError(f"no reply from {client.srv_name} in {timeout:g} s")
        if on_retry is not None:
            on_retry()


TEARDOWN_LIMIT_S = 8.0   # below `orbit-opt up`'s 10 s SIGINT grace
SPIN_SLICE_S = 0.2       # how often the main thread looks at the stop flag


def stop_requested() -> bool:
    import orbit_opt_nodes
    return orbit_opt_nodes.STOP_REQUESTED


def spin_node(make_node, args=None, threads: int = 1) -> None:
    """rclpy.init, build, spin until SIGINT/SIGTERM, clean shutdown (exit code 0).

    The stop is ours, not rclpy's: rclpy's signal handlers are not installed (CI showed an
    idle node that outlived SIGINT and SIGTERM, with rclpy's handler chained to ours and the
    executor waiting forever). orbit_opt_nodes' handler only sets a flag; the executor spins
    in SPIN_SLICE_S slices, so the main thread returns to Python, runs the handler and sees the
    flag within a slice. A callback that is running is finished first.

    Teardown is watched: if closing the node takes longer than TEARDOWN_LIMIT_S, every
    thread's stack goes to the log and the process exits 1 (a C-level watchdog, so it fires
    even when a native call holds the GIL). After a clean teardown the process ends with
    os._exit(0): everything of ours is closed and flushed by then, and the interpreter's own
    finalization (native libraries' static destructors) is not needed and is not run.
    """
    import orbit_opt_nodes
    if stop_requested():   # SIGINT/SIGTERM while importing
        return
    orbit_opt_nodes.install_stop_handlers()   # again: a node started from another script
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = ex = None
    try:
        node = make_node()
        ex = MultiThreadedExecutor(num_threads=threads) if threads > 1 else SingleThreadedExecutor()
        ex.add_node(node)
        while rclpy.ok() and not stop_requested():
            ex.spin_once(timeout_sec=SPIN_SLICE_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok() and not stop_requested():
            raise          # a real failure while the node was meant to run
    finally:
        faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S, exit=True)
        if node is not None:
            close = getattr(node, "close", None)
            if close:
                close()
            if ex is not None:
                # the executor's last wait may still hold the node's entities in use, and a
                # node finalised before them can deadlock in the DDS layer (ros2/rclpy#456);
                # shutdown drops that wait, so destroy_node destroys them before the node
                ex.shutdown(timeout_sec=0)
            node.destroy_node()
        rclpy.try_shutdown()
    # reached only after a clean teardown (an exception propagates past this point)
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
