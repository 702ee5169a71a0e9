"""de_manager: accepts transfer requests, runs DE campaigns over the evaluators, refines.

Services answer at once (a run id); the campaign runs in a worker thread, one run at a time
from a queue, publishing /orbit_opt/convergence every generation and the final
/orbit_opt/result (latched). The /orbit_opt/solve_transfer action wraps the same queue.
"""
from __future__ import annotations

import collections
import threading
import time
import uuid

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from orbit_opt import catalogue
from orbit_opt.cost import TransferEvaluator
from orbit_opt.problems import ProblemError
from orbit_opt.refine import Refiner, RefineResult
from orbit_opt.solve import Campaign
from orbit_opt.trajectory import sample
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S
from orbit_opt_msgs.action import SolveTransfer

from . import common, convert
from .dispatch import BatchRejected, Cancelled, Dispatcher

R = M.TransferResult


class Run:
    def __init__(self, run_id, problem):
        self.run_id = run_id
        self.problem = problem
        self.problem_msg = convert.problem_to_msg(problem)
        self.state = "queued"
        self.generation = 0
        self.evaluations = 0
        self.best_j = float("nan")
        self.t_start = None
        self.t_end = None
        self.cancel = threading.Event()
        self.done = threading.Event()
        self.result: M.TransferResult | None = None
        self.listeners = []   # callables(Convergence)

    def status_msg(self) -> M.RunStatus:
        now = self.t_end or time.time()
        return M.RunStatus(run_id=self.run_id, problem=self.problem.name, state=self.state,
                           generation=self.generation, evaluations=self.evaluations,
                           best_j_mod=float(self.best_j),
                           elapsed_s=float(now - self.t_start) if self.t_start else 0.0)


class DEManager(Node):
    def __init__(self):
        super().__init__("de_manager")
        dp = self.declare_parameter
        self.max_population = int(dp("max_population", 1000).value)
        self.max_evaluations = int(dp("max_evaluations", 50_000_000).value)
        self.max_queue = int(dp("max_queue", 100).value)
        self.refine_timeout_s = float(dp("refine_timeout_s", 1800.0).value)
        self.candidate_timeout_s = float(dp("candidate_refine_timeout_s", 600.0).value)
        self.cbg = ReentrantCallbackGroup()
        self.dispatcher = Dispatcher(self, self.cbg,
                                     timeout_s=float(dp("batch_timeout_s", 60.0).value),
                                     chunks_per_evaluator=int(dp("chunks_per_evaluator", 1).value))
        self.catalogue = {p.name: p for p in catalogue.builtin_all()}
        self.runs: "collections.OrderedDict[str, Run]" = collections.OrderedDict()
        self.queue: "collections.deque[Run]" = collections.deque()
        self.queue_cv = threading.Condition()
        self.closing = False
        self.pub_conv = self.create_publisher(M.Convergence, f"{common.NS}/convergence", common.STREAM)
        self.pub_result = self.create_publisher(M.TransferResult, f"{common.NS}/result", common.LATCHED)
        self.create_subscription(M.ProblemCatalog, f"{common.NS}/problems", self.on_catalog,
                                 common.LATCHED, callback_group=self.cbg)
        self.create_service(S.RequestTransfer, f"{common.NS}/request_transfer", self.on_request,
                            callback_group=self.cbg)
        self.create_service(S.GetResult, f"{common.NS}/get_result", self.on_get_result,
                            callback_group=self.cbg)
        self.create_service(S.CancelRun, f"{common.NS}/cancel", self.on_cancel,
                            callback_group=self.cbg)
        self.refine_client = self.create_client(S.Refine, f"{common.NS}/refine",
                                                callback_group=self.cbg)
        self.action = ActionServer(self, SolveTransfer, f"{common.NS}/solve_transfer",
                                   execute_callback=self.on_action_execute,
                                   goal_callback=lambda goal: GoalResponse.ACCEPT,
                                   cancel_callback=lambda gh: CancelResponse.ACCEPT,
                                   callback_group=self.cbg)
        self.worker = threading.Thread(target=self.work, name="campaigns", daemon=True)
        self.worker.start()
        self.get_logger().info("ready")

    # ---- catalogue --------------------------------------------------------------------------
    def on_catalog(self, msg):
        for pm in msg.problems:
            try:
                p = convert.problem_from_msg(pm)
            except ProblemError as exc:
                self.get_logger().warn(f"catalogue entry {pm.name!r} ignored: {exc}")
                continue
            self.catalogue[p.name] = p

    # ---- requests ---------------------------------------------------------------------------
    def submit(self, problem_name, problem_msg, overrides) -> Run:
        """Validate and queue; raises ProblemError with a message naming the field."""
        if problem_name:
            if problem_name not in self.catalogue:
                raise ProblemError(f"unknown problem {problem_name!r}; known: "
                                   f"{', '.join(sorted(self.catalogue))}")
            p = self.catalogue[problem_name]
        else:
            if not problem_msg.name:
                raise ProblemError("problem_name: give a catalogue name or a full problem")
            p = convert.problem_from_msg(problem_msg)
        p = p.with_overrides(list(overrides))
        d = p.de
        if d.population > self.max_population:
            raise ProblemError(f"de.population: {d.population} exceeds this manager's limit "
                               f"{self.max_population}")
        budget = d.population * (d.max_generations + 1) * d.restarts
        if budget > self.max_evaluations:
            raise ProblemError(f"de: population x generations x restarts = {budget} exceeds "
                               f"this manager's limit {self.max_evaluations} evaluations")
        with self.queue_cv:
            if len(self.queue) >= self.max_queue:
                raise ProblemError(f"queue full ({self.max_queue} runs waiting)")
            run = Run(uuid.uuid4().hex[:12], p)
            self.runs[run.run_id] = run
            while len(self.runs) > 1000:   # forget the oldest finished runs
                oldest = next(r for r in self.runs.values())
                if not oldest.done.is_set():
                    break
                self.runs.popitem(last=False)
            self.queue.append(run)
            self.queue_cv.notify()
        self.get_logger().info(f"run {run.run_id}: queued {p.name}")
        return run

    def on_request(self, req, resp):
        try:
            run = self.submit(req.problem_name, req.problem, req.overrides)
        except ProblemError as exc:
            resp.accepted, resp.error = False, str(exc)
            return resp
        except Exception as exc:
            resp.accepted, resp.error = False, f"invalid request: {exc}"
            return resp
        resp.accepted, resp.run_id = True, run.run_id
        return resp

    def on_get_result(self, req, resp):
        if not req.run_id:
            resp.found = True
            resp.runs = [r.status_msg() for r in list(self.runs.values())]
            return resp
        run = self.runs.get(req.run_id)
        if run is None:
            resp.found, resp.error = False, f"unknown run id {req.run_id!r}"
            return resp
        resp.found = True
        resp.runs = [run.status_msg()]
        if run.result is not None:
            resp.result = run.result
        return resp

    def on_cancel(self, req, resp):
        run = self.runs.get(req.run_id)
        if run is None:
            resp.ok, resp.error = False, f"unknown run id {req.run_id!r}"
            return resp
        if run.done.is_set():
            resp.ok, resp.state = False, run.state
            resp.error = f"run {req.run_id} already {run.state}"
            return resp
        run.cancel.set()
        with self.queue_cv:
            if run in self.queue:
                self.queue.remove(run)
                self.finish(run, R.STATUS_CANCELLED, "cancelled before start")
        resp.ok, resp.state = True, "cancelling" if not run.done.is_set() else run.state
        return resp

    def on_action_execute(self, goal_handle):
        g = goal_handle.request
        try:
            run = self.submit(g.problem_name, g.problem, g.overrides)
        except ProblemError as exc:
            goal_handle.abort()
            return SolveTransfer.Result(result=M.TransferResult(
                status=R.STATUS_INVALID_REQUEST, error=str(exc)))
        run.listeners.append(lambda conv: goal_handle.publish_feedback(
            SolveTransfer.Feedback(convergence=conv)))
        while not run.done.wait(0.1):
            if goal_handle.is_cancel_requested:
                run.cancel.set()
        if run.state == "cancelled" and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif run.result.status in (R.STATUS_SUCCESS, R.STATUS_NOT_CONVERGED):
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return SolveTransfer.Result(result=run.result)

    # ---- campaigns --------------------------------------------------------------------------
    def work(self):
        while True:
            with self.queue_cv:
                while not self.queue and not self.closing:
                    self.queue_cv.wait(0.5)
                if self.closing:
                    return
                run = self.queue.popleft()
            try:
                self.execute(run)
            except Exception as exc:   # a failed run must not stop the queue
                self.get_logger().error(f"run {run.run_id} failed: {exc}")
                self.finish(run, R.STATUS_FAILED, str(exc))

    def execute(self, run: Run):
        run.state = "running"
        run.t_start = time.time()
        p = run.problem
        def batch(rows):
            return self.dispatcher.evaluate(
                run.problem_msg, rows, run_id=run.run_id, generation=run.generation,
                cancelled=run.cancel.is_set,
                on_wait=lambda w: setattr(run, "state", "waiting_for_evaluators" if w else "running"))

        def on_generation(restart, gen):
            run.generation = gen.index
            run.evaluations = evals_before[0] + gen.evaluations
            run.best_j = gen.best_cost
            elapsed = time.time() - run.t_start
            conv = M.Convergence(
                stamp=convert.stamp_now(self), run_id=run.run_id, generation=gen.index,
                evaluations=run.evaluations, best_j_mod=gen.best_cost,
                median_j_mod=gen.median_cost, parameter_names=list(run.problem_msg.bounds.names),
                best_parameters=convert.as_float_list(gen.best), elapsed_s=elapsed,
                evaluations_per_s=run.evaluations / elapsed if elapsed > 0 else 0.0,
                live_evaluators=len(self.dispatcher.live_evaluators()))
            self.pub_conv.publish(conv)
            for cb in list(run.listeners):
                cb(conv)
            if gen.stop_reason:
                evals_before[0] += gen.evaluations

        evals_before = [0]

        def refine_many(chis):
            run.state = "refining"
            try:
                reqs = [S.Refine.Request(run_id=run.run_id, problem=run.problem_msg,
                                         parameters=convert.as_float_list(c)) for c in chis]
                resps = self.dispatcher.map_refine(
                    reqs, timeout_s=self.candidate_timeout_s, cancelled=run.cancel.is_set,
                    on_wait=lambda w: setattr(run, "state", "waiting_for_evaluators" if w else "refining"))
                return [RefineResult(np.asarray(r.result.parameters, float), None) for r in resps]
            finally:
                run.state = "running"

        campaign = Campaign(p, batch=batch, refine_many=refine_many,
                            on_generation=on_generation, should_stop=run.cancel.is_set,
                            log=lambda m: self.get_logger().info(f"run {run.run_id}: {m}"))
        try:
            res = campaign.run()
        except Cancelled:
            self.finish(run, R.STATUS_CANCELLED, "cancelled")
            return
        except BatchRejected as exc:
            self.finish(run, R.STATUS_INVALID_REQUEST, f"evaluator rejected the problem: {exc}")
            return
        if res.status == "cancelled":
            self.finish(run, R.STATUS_CANCELLED, "cancelled")
            return
        ev = campaign.final_ev
        if p.refinement.enabled and res.chi is not None:
            # final polish of the archive's best by the refiner node, which publishes it
            run.state = "refining"
            try:
                polished = self.refine_remote(run, res.chi, ev)
            except Cancelled:
                self.finish(run, R.STATUS_CANCELLED, "cancelled")
                return
            if polished.evaluation.j_mod < res.evaluation.j_mod:
                res.chi, res.evaluation = polished.chi, polished.evaluation
                if res.status == "not_converged" and res.archive.add(polished.chi, polished.evaluation):
                    res.status = "converged"
        traj = convert.trajectory_to_msg(sample(ev, res.chi), run.run_id, p.name,
                                         convert.stamp_now(self))
        status = R.STATUS_SUCCESS if res.status == "converged" else R.STATUS_NOT_CONVERGED
        err = "" if status == R.STATUS_SUCCESS else (
            f"no extremal with J_mod <= {campaign.tolerance:.0e} found; best J_mod "
            f"{res.evaluation.j_mod:.3e} returned")
        msg = convert.evaluation_to_result(
            res.evaluation, res.chi, ev.residual_names, run_id=run.run_id, problem=p.name,
            status=status, error=err, trajectory=traj, evaluations=res.evaluations,
            generations=res.generations, wall_time_s=time.time() - run.t_start,
            stamp=convert.stamp_now(self))
        self.finish(run, status, err, msg)

    def refine_remote(self, run: Run, chi, ev: TransferEvaluator) -> RefineResult:
        """The refiner node's polish of chi, re-evaluated with ev (refinement tolerance)."""
        p = run.problem
        if self.refine_client.wait_for_service(timeout_sec=2.0):
            req = S.Refine.Request(run_id=run.run_id, problem=run.problem_msg,
                                   parameters=convert.as_float_list(chi))
            fut = self.refine_client.call_async(req)
            t0 = time.time()
            while not fut.done() and time.time() - t0 < self.refine_timeout_s:
                if run.cancel.is_set():
                    fut.cancel()
                    raise Cancelled()
                time.sleep(0.01)
            if fut.done() and fut.exception() is None and fut.result().ok:
                out = np.asarray(fut.result().result.parameters, float)
                return RefineResult(out, ev.evaluate(out), [("remote", float("nan"), 0)])
            self.get_logger().warn("refiner did not answer; refining locally")
        else:
            self.get_logger().warn("no refiner node; refining locally")
        return Refiner(p).refine(chi)

    def finish(self, run: Run, status: int, error: str, msg: M.TransferResult | None = None):
        if run.done.is_set():
            return
        if msg is None:
            msg = M.TransferResult(run_id=run.run_id, problem=run.problem.name, status=status,
                                   error=error, stamp=convert.stamp_now(self),
                                   evaluations=run.evaluations, generations=run.generation,
                                   wall_time_s=time.time() - (run.t_start or time.time()))
        # the result is set before the state says done: GetResult reads the state first
        run.result = msg
        run.t_end = time.time()
        run.state = {R.STATUS_SUCCESS: "done", R.STATUS_NOT_CONVERGED: "done",
                     R.STATUS_CANCELLED: "cancelled"}.get(status, "failed")
        self.pub_result.publish(msg)
        run.done.set()
        self.get_logger().info(f"run {run.run_id}: {run.state} ({error or 'ok'})")

    def close(self):
        with self.queue_cv:
            self.closing = True
            for run in self.runs.values():
                run.cancel.set()
            self.queue_cv.notify_all()


def main(args=None):
    common.spin_node(DEManager, args=args, threads=8)


if __name__ == "__main__":
    main()
