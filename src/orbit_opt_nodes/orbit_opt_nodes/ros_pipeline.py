"""The strategies' Pipeline over ROS: rows to the evaluators' evaluate_batch services, jobs to
their refine services, the final polish to the refiner node, generations on
/orbit_opt/convergence and stage progress on /orbit_opt/progress. No dynamics here."""
from __future__ import annotations

import threading
import time

import numpy as np

from orbit_opt.strategies import Cancelled as StrategyCancelled
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S

from . import convert
from .dispatch import Cancelled


class RosPipeline:
    def __init__(self, manager, run):
        self.m, self.run = manager, run
        self._evals_before = 0

    # ---- work ---------------------------------------------------------------------------
    def _on_wait(self, busy_state):
        return lambda waiting: self.state("waiting_for_evaluators" if waiting else busy_state)

    def evaluate(self, kind, rows, generation=0):
        run = self.run
        try:
            out = self.m.dispatcher.evaluate(
                run.problem_msg, rows, run_id=run.run_id, generation=generation, kind=kind,
                cancelled=run.cancel.is_set, on_wait=self._on_wait(run.state_busy))
        except Cancelled:
            raise StrategyCancelled()
        if kind != "j_mod":
            run.evaluations += len(out)
        return out

    def jobs(self, kind, payloads, accept=None):
        run = self.run
        reqs = [S.Refine.Request(run_id=run.run_id, job=kind, job_index=k, problem=run.problem_msg,
                                 parameters=convert.as_float_list(x))
                for k, x in enumerate(payloads)]
        try:
            resps = self.m.dispatcher.map_refine(
                reqs, timeout_s=self.m.candidate_timeout_s, cancelled=run.cancel.is_set,
                on_wait=self._on_wait("refining"),
                accept=None if accept is None else
                (lambda resp: accept(convert.job_result_from_response(resp))))
        except Cancelled:
            raise StrategyCancelled()
        results = [None if r is None else convert.job_result_from_response(r) for r in resps]
        for r in results:
            self.note_best(r)
        return results

    def note_best(self, r):
        """Keep the best point a job returned (for a run stopped by its time budget): the
        highest-m_f record (paper 001), else the lowest-J_mod evaluation (paper 000)."""
        b = self.run.best
        if r is None or r.chi is None:
            return
        if r.record is not None and "m_f_kg" in r.record:
            if b.get("record") is None or r.record["m_f_kg"] > b["record"]["m_f_kg"]:
                b.update(record=r.record, chi=np.asarray(r.chi), note=r.note)
        elif r.evaluation is not None and b.get("record") is None and (
                b.get("evaluation") is None or r.evaluation.j_mod < b["evaluation"].j_mod):
            b.update(evaluation=r.evaluation, chi=np.asarray(r.chi),
                     residual_names=[f"r{i}" for i in range(len(r.evaluation.residuals))])

    def refine_final(self, chi):
        """The refiner node's polish (None when there is none or it does not answer)."""
        run, m = self.run, self.m
        if not m.refine_client.wait_for_service(timeout_sec=2.0):
            m.get_logger().warn("no refiner node; refining locally")
            return None
        done = threading.Event()
        fut = m.refine_client.call_async(S.Refine.Request(
            run_id=run.run_id, job="polish", problem=run.problem_msg,
            parameters=convert.as_float_list(chi)))
        fut.add_done_callback(lambda _f: done.set())
        t_end = time.time() + m.refine_timeout_s
        while not done.wait(0.1):
            if run.cancel.is_set():
                fut.cancel()
                raise StrategyCancelled()
            if time.time() > t_end:
                break
        if fut.done() and fut.exception() is None and fut.result().ok:
            return np.asarray(fut.result().result.parameters, float)
        m.get_logger().warn("refiner did not answer; refining locally")
        return None

    # ---- publishing ---------------------------------------------------------------------
    def generation(self, restart, gen):
        run, m = self.run, self.m
        run.generation = gen.index
        run.evaluations = self._evals_before + gen.evaluations
        run.best_j = gen.best_cost
        if np.isfinite(gen.best_cost) and (run.best.get("row") is None
                                           or gen.best_cost <= run.best["cost"]):
            run.best.update(row=np.asarray(gen.best, float), cost=float(gen.best_cost))
        elapsed = time.time() - run.t_start
        conv = M.Convergence(
            stamp=convert.stamp_now(m), run_id=run.run_id, generation=gen.index,
            evaluations=run.evaluations, best_j_mod=gen.best_cost, median_j_mod=gen.median_cost,
            parameter_names=list(run.problem_msg.bounds.names),
            best_parameters=convert.as_float_list(gen.best), elapsed_s=elapsed,
            evaluations_per_s=run.evaluations / elapsed if elapsed > 0 else 0.0,
            live_evaluators=len(m.dispatcher.live_evaluators()))
        m.pub_conv.publish(conv)
        for cb in list(run.listeners):
            cb(conv)
        if gen.stop_reason:
            self._evals_before += gen.evaluations

    def progress(self, stage, index, values, note="", job=0):
        msg = convert.progress_msg(self.run.run_id, self.m.get_name(), stage, index, values,
                                   note, job, convert.stamp_now(self.m))
        self.m.pub_progress.publish(msg)
        for cb in list(self.run.progress_listeners):
            cb(msg)

    def state(self, state):
        if state in ("running", "refining"):
            self.run.state_busy = state
        self.run.state = state

    def cancelled(self):
        return self.run.cancel.is_set()

    def log(self, msg):
        self.m.get_logger().info(f"run {self.run.run_id}: {msg}")
