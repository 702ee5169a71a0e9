"""evaluator: serves evaluate_batch for the DE manager; one per core, any host in the domain.

Each evaluator has its own service, /orbit_opt/evaluators/<node name>/evaluate_batch, so the
manager can address and re-dispatch batches per evaluator; joining and leaving is seen in
the ROS graph. Compiled dynamics are cached per problem (and on disk across processes).
A heartbeat (/orbit_opt/evaluator_status) says which requests it is computing, so the manager
can tell a lost request from a slow one; /diagnostics carries the same for operators.
"""
from __future__ import annotations

import collections
import os
import socket
import sys
import threading
import time

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node

from orbit_opt.errors import ProblemError
from orbit_opt import registry
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S

from . import common, convert

MAX_ROWS = 100_000
CACHE_SIZE = 8


class Evaluator(Node):
    def __init__(self):
        super().__init__("evaluator")
        self.delay_s = float(self.declare_parameter("delay_s", 0.0).value)  # for fault tests
        self.srv = self.create_service(S.EvaluateBatch, common.evaluator_service(self.get_name()),
                                       self.on_batch)
        # jobs (candidate polishing, family traces) are spread over the evaluators as well (the
        # refiner node does the final polish and publishes the trajectory)
        self.pub_progress = self.create_publisher(M.Progress, common.PROGRESS_TOPIC, common.STREAM)
        self.create_service(S.Refine, common.evaluator_service(self.get_name(), common.REFINE_SERVICE),
                            self.on_refine)
        # a run that ended (cancelled, or done elsewhere) stops this node's job for it at its
        # next progress step; the subscription has its own callback group so it is heard
        # while a job runs
        self.ended: set[str] = set()
        self.create_subscription(M.TransferResult, f"{common.NS}/result",
                                 lambda m: self.ended.add(m.run_id), common.LATCHED,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        # the heartbeat runs in its own callback group, so it keeps beating during a request
        self.holding: set[str] = set()
        self.counts = collections.Counter()
        self.recent = collections.deque()   # (t, rows) for rows_per_s
        self.lock = threading.Lock()
        self.hostname = socket.gethostname()
        self.cpus = len(os.sched_getaffinity(0))
        self.started = convert.stamp_now(self)
        self.pub_status = self.create_publisher(M.EvaluatorStatus, common.STATUS_TOPIC,
                                                common.HEARTBEAT)
        from diagnostic_msgs.msg import DiagnosticArray
        self._diag_array = DiagnosticArray
        self.pub_diag = self.create_publisher(DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                              common.DIAGNOSTICS)
        period = float(self.declare_parameter("status_period_s", 0.5).value)
        self.beats = 0
        self.create_timer(period, self.beat, callback_group=MutuallyExclusiveCallbackGroup())
        self.beat()
        self.get_logger().info(f"serving {common.evaluator_service(self.get_name())}")

    # ---- heartbeat ----------------------------------------------------------------------
    def _hold(self, key, on: bool, rows: int = 0, job: bool = False, rejected: bool = False):
        """Note a request taken or finished. A job (long, rare) is announced at once; a batch
        only in the next periodic heartbeat: two extra messages per batch would wake the
        manager's executor twice more per request (measured: most of its CPU with small
        batches), and the manager's triage needs a request listed only if it runs for longer
        than a heartbeat period."""
        with self.lock:
            if on:
                self.holding.add(key)
            else:
                self.holding.discard(key)
                self.counts["rejected" if rejected else ("jobs" if job else "batches")] += 1
                self.counts["rows"] += rows
                if rows:
                    self.recent.append((time.time(), rows))
        if job:
            self.publish_status()

    def publish_status(self):
        now = time.time()
        with self.lock:
            while self.recent and now - self.recent[0][0] > 10.0:
                self.recent.popleft()
            rate = sum(n for _, n in self.recent) / 10.0
            msg = M.EvaluatorStatus(
                stamp=convert.stamp_now(self), evaluator=self.get_name(), hostname=self.hostname,
                cpus=self.cpus,
                started=self.started,
                holding=sorted(self.holding), batches_done=self.counts["batches"],
                rows_done=self.counts["rows"], jobs_done=self.counts["jobs"],
                rejected=self.counts["rejected"], rows_per_s=rate)
        self.pub_status.publish(msg)
        return msg

    def beat(self):
        msg = self.publish_status()
        self.beats += 1
        if self.beats % 2:   # /diagnostics at about 1 Hz, its usual rate
            return
        busy = f"computing {len(msg.holding)} request(s)" if msg.holding else "idle"
        st = common.diagnostic_status(
            f"orbit_opt: evaluator {self.get_name()}", "ok", busy,
            {"holding": " ".join(msg.holding), "batches_done": msg.batches_done,
             "rows_done": msg.rows_done, "jobs_done": msg.jobs_done, "rejected": msg.rejected,
             "rows_per_s": f"{msg.rows_per_s:.1f}"}, hardware_id=self.hostname)
        self.pub_diag.publish(self._diag_array(header=self._header(msg.stamp), status=[st]))

    @staticmethod
    def _header(stamp):
        from std_msgs.msg import Header
        return Header(stamp=stamp)

    def on_batch(self, req, resp):
        key = common.request_key(req.batch.run_id, req.batch.batch_id)
        self.get_logger().debug(f"batch {key} received")   # --log-level debug: trace losses
        self._hold(key, True)
        rows = 0
        try:
            resp = self._batch(req, resp)
            rows = len(req.batch.indices) if resp.ok else 0
            return resp
        finally:
            self._hold(key, False, rows=rows, rejected=not resp.ok)
            self.get_logger().debug(f"batch {key} answered")

    def on_refine(self, req, resp):
        key = common.request_key(req.run_id, req.request_id)
        self._hold(key, True, job=True)
        try:
            return self._refine(req, resp)
        finally:
            self._hold(key, False, job=True, rejected=not resp.ok)

    @common.guarded("evaluation failed")
    def _batch(self, req, resp):
        b = req.batch
        t0, cpu0 = time.time(), time.thread_time()
        kind = b.kind or "j_mod"
        n = int(b.n_params)
        p = convert.problem_from_msg(req.problem)
        if n != registry.row_columns(kind, p):
            raise ProblemError(f"batch.n_params: kind {kind!r} has {registry.row_columns(kind, p)} "
                               f"columns, got {n}")
        if len(b.parameters) != n * len(b.indices):
            raise ProblemError("batch.parameters: length must be n_params * len(indices)")
        if len(b.indices) > MAX_ROWS:
            raise ProblemError(f"batch: at most {MAX_ROWS} rows")
        rows = np.asarray(b.parameters, float).reshape(len(b.indices), n)
        out = registry.rows_full(kind, p, rows)
        if self.delay_s:
            time.sleep(self.delay_s)
        resp.ok = True
        r = resp.results = M.EvaluationResults(
            run_id=b.run_id, generation=b.generation, batch_id=b.batch_id,
            evaluator=self.get_name(), indices=list(b.indices),
            status=[int(s) for s in out.status], compute_s=time.time() - t0,
            cpu_s=time.thread_time() - cpu0)
        if kind == "j_mod":
            r.j_mod = convert.as_float_list(out.values[:, 0])
            r.n_residuals = out.residuals.shape[1]
            r.residuals = convert.as_float_list(np.nan_to_num(out.residuals, nan=1e300))
        else:
            r.n_values = out.values.shape[1]
            r.values = convert.as_float_list(out.values)
        return resp

    @common.guarded("refinement failed")
    def _refine(self, req, resp):
        t0 = time.time()
        p = convert.problem_from_msg(req.problem)
        job_no = int(req.job_index)

        def on_progress(stage, index, values, note="", job=job_no):
            if req.run_id in self.ended:
                why = f"run {req.run_id} ended; job {req.job!r} {req.job_index} stopped"
                self.get_logger().info(why)
                raise ProblemError(why)
            self.pub_progress.publish(convert.progress_msg(
                req.run_id, self.get_name(), stage, index, values, note, job,
                convert.stamp_now(self)))

        r = registry.job(req.job or "polish", p, req.parameters, on_progress)
        if self.delay_s:
            time.sleep(self.delay_s)
        convert.fill_job_response(resp, r, run_id=req.run_id, problem=p.name,
                                  wall_time_s=time.time() - t0)
        return resp


def main(args=None):
    common.spin_node(Evaluator, args=args if args is not None else sys.argv, threads=2)


if __name__ == "__main__":
    main()
