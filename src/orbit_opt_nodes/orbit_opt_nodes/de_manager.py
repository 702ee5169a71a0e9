"""de_manager: accepts transfer requests, runs DE campaigns over the evaluators, refines.

Services answer at once (a run id); the campaign runs in a worker thread, one run at a time
from a queue, publishing /orbit_opt/convergence every generation and the final
/orbit_opt/result (latched). The /orbit_opt/solve_transfer action wraps the same queue.
"""
from __future__ import annotations

import collections
import math
import threading
import time
import uuid

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from orbit_opt import catalogue, registry, strategies
from orbit_opt.equinoctial.problem import MEE
from orbit_opt.errors import ProblemError
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S
from orbit_opt_msgs.action import SolveTransfer

from . import common, convert, viz
from .dispatch import BatchRejected, Cancelled, Dispatcher
from .ros_pipeline import RosPipeline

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
        self.progress_listeners = []   # callables(Progress)
        self.state_busy = "running"
        self.time_budget_s = 0.0       # > 0: the run ends then, with its best point
        self.overrides = []            # as requested: the catalogue's problem, then these
        self.budget_hit = False
        self.best = {}                 # the best point so far (RosPipeline.note_best)

    def status_msg(self) -> M.RunStatus:
        now = self.t_end or time.time()
        return M.RunStatus(run_id=self.run_id, problem=self.problem.name, state=self.state,
                           dynamics=registry.dynamics_of(self.problem),
                           overrides=list(self.overrides),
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
        # > 0: a run waits (at most this long) until the recorder node has matched our streams
        self.wait_for_recorder_s = float(dp("wait_for_recorder_s", 0.0).value)
        self.recorder_node = str(dp("recorder_node", "recorder").value)
        # an unknown problem name waits at most this long for the problem server's answer
        self.catalogue_wait_s = float(dp("catalogue_wait_s", 10.0).value)
        self.refine_timeout_s = float(dp("refine_timeout_s", 1800.0).value)
        self.candidate_timeout_s = float(dp("candidate_refine_timeout_s", 600.0).value)
        self.cbg = ReentrantCallbackGroup()
        self.dispatcher = Dispatcher(self, self.cbg,
                                     timeout_s=float(dp("batch_timeout_s", 60.0).value),
                                     chunks_per_evaluator=int(dp("chunks_per_evaluator", 1).value),
                                     stale_s=float(dp("evaluator_stale_s", 3.0).value),
                                     lost_after_s=float(dp("request_lost_after_s", 1.0).value),
                                     idle_lost_s=float(dp("request_idle_lost_s", 10.0).value),
                                     audit_rows=int(dp("audit_rows", 1).value),
                                     min_request_s=float(dp("min_request_s", 0.02).value),
                                     local_rows=self.local_rows)
        self._local_problems = {}
        self.catalogue = {p.name: p for p in catalogue.builtin_all()}
        self.runs: "collections.OrderedDict[str, Run]" = collections.OrderedDict()
        self.queue: "collections.deque[Run]" = collections.deque()
        self.queue_cv = threading.Condition()
        self.token_lock = threading.Lock()
        # request_token -> run id; a resend comes seconds later, so the newest 10 000 suffice
        self.tokens: "collections.OrderedDict[str, str]" = collections.OrderedDict()
        self.closing = False
        self.pub_conv = self.create_publisher(M.Convergence, f"{common.NS}/convergence", common.STREAM)
        self.pub_progress = self.create_publisher(M.Progress, common.PROGRESS_TOPIC, common.STREAM)
        self.pub_result = self.create_publisher(M.TransferResult, f"{common.NS}/result", common.LATCHED)
        self.pub_markers = self.create_publisher(viz.MarkerArray, viz.MARKERS_TOPIC, viz.QOS)
        self.pub_path = self.create_publisher(viz.Path, viz.PATH_TOPIC, viz.QOS)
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
        self.list_client = self.create_client(S.ListProblems, f"{common.NS}/list_problems",
                                              callback_group=self.cbg)
        self.action = ActionServer(self, SolveTransfer, f"{common.NS}/solve_transfer",
                                   execute_callback=self.on_action_execute,
                                   goal_callback=lambda goal: GoalResponse.ACCEPT,
                                   cancel_callback=lambda gh: CancelResponse.ACCEPT,
                                   callback_group=self.cbg)
        from diagnostic_msgs.msg import DiagnosticArray
        self._diag_array = DiagnosticArray
        self.pub_diag = self.create_publisher(DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                              common.DIAGNOSTICS)
        self.create_timer(1.0, self.publish_diagnostics, callback_group=self.cbg)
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

    def _refresh_catalogue(self, name: str) -> None:
        """Ask the problem server for its problems now, when `name` is not in our catalogue: a
        problem defined a moment ago may not have reached us on the latched topic yet (define,
        then request at once). A problem server started a moment ago may not even be
        discovered yet (measured: 2 of 3 requests sent 1 s after a late problem server started
        were refused), so we wait up to catalogue_wait_s for its service; a name it does not
        know is refused as soon as it has answered."""
        deadline = time.monotonic() + self.catalogue_wait_s
        while name not in self.catalogue:
            left = deadline - time.monotonic()
            if left <= 0:
                self.get_logger().warn(f"problem {name!r}: no answer from "
                                       f"{common.NS}/list_problems in {self.catalogue_wait_s} s")
                return
            if not self.list_client.service_is_ready():
                time.sleep(min(0.1, left))
                continue
            done = threading.Event()
            fut = self.list_client.call_async(S.ListProblems.Request())
            fut.add_done_callback(lambda f: done.set())
            if not done.wait(min(2.0, left)):   # lost: ask again while time is left
                self.list_client.remove_pending_request(fut)
                continue
            self.on_catalog(fut.result())
            return

    # ---- requests ---------------------------------------------------------------------------
    def submit(self, problem_name, problem_msg, overrides, refresh: bool = True,
               time_budget_s: float = 0.0) -> Run:
        """Validate and queue; raises ProblemError with a message naming the field."""
        if not (math.isfinite(time_budget_s) and time_budget_s >= 0.0):
            raise ProblemError(f"time_budget_s: must be a finite number >= 0 (0: none), got "
                               f"{time_budget_s}")
        if problem_name:
            if refresh and problem_name not in self.catalogue:
                self._refresh_catalogue(problem_name)
            if problem_name not in self.catalogue:
                raise ProblemError(f"unknown problem {problem_name!r}; known: "
                                   f"{', '.join(sorted(self.catalogue))}")
            p = self.catalogue[problem_name]
        else:
            if not problem_msg.name:
                raise ProblemError("problem_name: give a catalogue name or a full problem")
            p = convert.problem_from_msg(problem_msg)
        p = p.with_overrides(list(overrides))
        section = "search" if registry.dynamics_of(p) != MEE else "de"
        population, budget = p.evaluation_budget()
        if population > self.max_population:
            raise ProblemError(f"{section}.population: {population} exceeds this manager's "
                               f"limit {self.max_population}")
        if budget > self.max_evaluations:
            raise ProblemError(f"{section}: population x generations (x restarts) = {budget} "
                               f"exceeds this manager's limit {self.max_evaluations} evaluations")
        with self.queue_cv:
            if len(self.queue) >= self.max_queue:
                raise ProblemError(f"queue full ({self.max_queue} runs waiting)")
            run = Run(uuid.uuid4().hex[:12], p)
            run.time_budget_s = float(time_budget_s)
            run.overrides = list(overrides)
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
        # a request_token seen before is a client's retry after a lost reply: the same run
        token = req.request_token
        if req.problem_name and req.problem_name not in self.catalogue:
            self._refresh_catalogue(req.problem_name)   # may wait: not under token_lock
        with self.token_lock:
            if token and token in self.tokens:
                resp.accepted, resp.run_id = True, self.tokens[token]
                return resp
            try:
                run = self.submit(req.problem_name, req.problem, req.overrides, refresh=False,
                                  time_budget_s=req.time_budget_s)
            except ProblemError as exc:
                resp.accepted, resp.error = False, str(exc)
                return resp
            except Exception as exc:
                resp.accepted, resp.error = False, f"invalid request: {exc}"
                return resp
            if token:
                self.tokens[token] = run.run_id
                while len(self.tokens) > 10_000:
                    self.tokens.popitem(last=False)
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
            run = self.submit(g.problem_name, g.problem, g.overrides,
                              time_budget_s=g.time_budget_s)
        except ProblemError as exc:
            goal_handle.abort()
            return SolveTransfer.Result(result=M.TransferResult(
                status=R.STATUS_INVALID_REQUEST, error=str(exc)))
        run.listeners.append(lambda conv: goal_handle.publish_feedback(
            SolveTransfer.Feedback(convergence=conv)))
        run.progress_listeners.append(lambda prog: goal_handle.publish_feedback(
            SolveTransfer.Feedback(progress=prog)))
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

    # ---- the manager's own evaluations (audits) and health -----------------------------------
    def local_rows(self, kind, problem_msg, rows):
        """Rows evaluated here, as an evaluator would answer them (audit.py settles
        disagreements with this)."""
        key = id(problem_msg)
        if key not in self._local_problems:
            self._local_problems = {key: convert.problem_from_msg(problem_msg)}
        out = registry.rows_full(kind, self._local_problems[key], rows).values
        return out[:, :1] if kind == "j_mod" else out

    def publish_diagnostics(self):
        d = self.dispatcher
        live = d.live_evaluators()
        active = [r for r in self.runs.values() if not r.done.is_set() and r.state != "queued"]
        run = active[0] if active else None
        waiting = run is not None and run.state == "waiting_for_evaluators"
        level = "warn" if waiting or (run is not None and not live) else "ok"
        values = {"evaluators_reachable": len(live),
                  "evaluators": " ".join(s.rsplit("/", 2)[-2] for s in live),
                  "evaluators_dropped": " ".join(sorted(d.banned)),
                  "queue": len(self.queue), **d.stats}
        if run is not None:
            values.update(run_id=run.run_id, problem=run.problem.name, state=run.state,
                          generation=run.generation, evaluations=run.evaluations,
                          best_j_mod=f"{run.best_j:.6g}",
                          elapsed_s=f"{time.time() - run.t_start:.1f}")
        msg = (f"run {run.run_id}: {run.state}" if run is not None else "idle") + \
            (f"; {len(live)} evaluator(s) reachable" if run is not None else "")
        from std_msgs.msg import Header
        st = common.diagnostic_status("orbit_opt: de_manager", level, msg, values)
        self.pub_diag.publish(self._diag_array(header=Header(stamp=convert.stamp_now(self)),
                                               status=[st]))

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

    def _recorder_matched(self) -> bool:
        """The recorder subscribes to our streams and result, and every listed subscriber of
        them is matched to our publishers (data sent now reaches it)."""
        for topic, pub in ((f"{common.NS}/convergence", self.pub_conv),
                           (common.PROGRESS_TOPIC, self.pub_progress),
                           (f"{common.NS}/result", self.pub_result)):
            subs = self.get_subscriptions_info_by_topic(topic)
            if not any(i.node_name == self.recorder_node for i in subs) or \
                    pub.get_subscription_count() < len(subs):
                return False
        return True

    def _wait_for_recorder(self, run: Run):
        # a run that starts before the recorder has matched our publishers (a request right
        # after `orbit-opt up`) could end before its messages reach it
        end = time.time() + self.wait_for_recorder_s
        while not self._recorder_matched():
            if time.time() > end or run.cancel.is_set() or self.closing:
                self.get_logger().warn(
                    f"run {run.run_id}: the recorder {self.recorder_node!r} has not matched our "
                    f"publishers after {self.wait_for_recorder_s:g} s; the run starts anyway")
                return
            time.sleep(0.05)

    def execute(self, run: Run):
        if self.wait_for_recorder_s > 0:
            self._wait_for_recorder(run)
        run.state = "running"
        run.t_start = time.time()
        p = run.problem
        timer = None
        if run.time_budget_s > 0:
            def expire():
                run.budget_hit = True
                run.cancel.set()
            timer = threading.Timer(run.time_budget_s, expire)
            timer.daemon = True
            timer.start()
        try:
            out = strategies.make(p).run(RosPipeline(self, run))
        except (Cancelled, strategies.Cancelled):
            if run.budget_hit:
                self.finish_best(run)
            else:
                self.finish(run, R.STATUS_CANCELLED, "cancelled")
            return
        except BatchRejected as exc:
            self.finish(run, R.STATUS_INVALID_REQUEST, f"evaluator rejected the problem: {exc}")
            return
        finally:
            if timer is not None:      # a run that ended first must not be cancelled later
                timer.cancel()
        status = R.STATUS_SUCCESS if out.status == "converged" else R.STATUS_NOT_CONVERGED
        if out.record is not None or registry.dynamics_of(p) != MEE:
            msg = convert.record_to_result(
                out.record, out.chi, run_id=run.run_id, problem=p.name, status=status,
                error="" if status == R.STATUS_SUCCESS else out.note,
                evaluations=max(out.evaluations, run.evaluations), generations=out.generations,
                wall_time_s=time.time() - run.t_start, stamp=convert.stamp_now(self),
                method=out.method)
            self.finish(run, status, msg.error, msg)
            return
        traj = None if out.trajectory is None else convert.trajectory_to_msg(
            out.trajectory, run.run_id, p.name, convert.stamp_now(self))
        msg = convert.evaluation_to_result(
            out.evaluation, out.chi, out.residual_names, run_id=run.run_id, problem=p.name,
            status=status, error="" if status == R.STATUS_SUCCESS else out.note,
            trajectory=traj, evaluations=max(out.evaluations, run.evaluations),
            generations=out.generations, wall_time_s=time.time() - run.t_start,
            stamp=convert.stamp_now(self))
        msg.method = out.method
        self.finish(run, status, msg.error, msg)

    def finish_best(self, run: Run):
        """A run stopped by its time budget: not_converged with the best point it found (a
        route's record, a polished point, or the DE's best row) and the reason."""
        b, stage = run.best, run.state_busy
        why = f"time budget of {run.time_budget_s:g} s reached while {stage}"
        base = dict(run_id=run.run_id, problem=run.problem.name,
                      status=R.STATUS_NOT_CONVERGED, evaluations=run.evaluations,
                      generations=run.generation, wall_time_s=time.time() - run.t_start,
                      stamp=convert.stamp_now(self))
        if b.get("record") is not None:
            error = f"{why}; best point: a route's m_f {b['record']['m_f_kg']:.4f} kg " \
                    f"({b.get('note') or 'not an exact optimum'})"
            msg = convert.record_to_result(b["record"], b["chi"], error=error, method="",
                                           **base)
        elif b.get("evaluation") is not None:
            error = f"{why}; best point: a polished point, J_mod {b['evaluation'].j_mod:.3e}"
            msg = convert.evaluation_to_result(b["evaluation"], b["chi"], b["residual_names"],
                                               error=error, **base)
        elif b.get("row") is not None:
            what = (f"J_mod {b['cost']:.3e}" if registry.dynamics_of(run.problem) == MEE else
                    f"energy-optimal m_f {-b['cost']:.4f} kg" if b["cost"] < 0 else
                    "no converged row")
            error = f"{why}; best point: the DE's best row ({what}), not refined"
            msg = convert.row_to_result(run.problem, b["row"], b["cost"], error=error, **base)
        else:
            error = f"{why}; no point evaluated yet"
            msg = None
        if msg is not None:
            msg.method = getattr(run.problem, "method", "")
        self.finish(run, R.STATUS_NOT_CONVERGED, error, msg)

    def finish(self, run: Run, status: int, error: str, msg: M.TransferResult | None = None):
        if run.done.is_set():
            return
        if msg is None:
            msg = M.TransferResult(run_id=run.run_id, problem=run.problem.name, status=status,
                                   error=error, stamp=convert.stamp_now(self),
                                   evaluations=run.evaluations, generations=run.generation,
                                   wall_time_s=time.time() - (run.t_start or time.time()))
        msg.overrides = list(run.overrides)
        # the result is set before the state says done: GetResult reads the state first
        run.result = msg
        run.t_end = time.time()
        run.state = {R.STATUS_SUCCESS: "done", R.STATUS_NOT_CONVERGED: "done",
                     R.STATUS_CANCELLED: "cancelled"}.get(status, "failed")
        self.publish_viz(run, msg)
        self.pub_result.publish(msg)
        run.done.set()
        self.get_logger().info(f"run {run.run_id}: {run.state} ({error or 'ok'})")

    def publish_viz(self, run: Run, msg: M.TransferResult):
        """Markers and path of a result with samples, before the result itself (the recorder
        files them under the run whose result carries their stamp)."""
        if not len(msg.trajectory.t_s):
            return
        try:
            markers, path = viz.build(msg, run.problem, int((run.t_start or 0.0) * 1e9))
        except Exception as exc:   # a picture must never cost the run its result
            self.get_logger().warn(f"run {run.run_id}: no markers ({type(exc).__name__}: {exc})")
            return
        self.pub_markers.publish(markers)
        self.pub_path.publish(path)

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
