"""Paper 001's five cases against their speed budgets: request -> result wall time through the
real graph (`orbit-opt up`, 2 evaluators, recording), and where the time goes.

  python bench/budgets.py [--only NAME] [--evaluators 2] [--override k=v ...] [--timeout 1800]
                          [--no-record]

Starts the graph once (ROS_DOMAIN_ID from the pid, localhost discovery), requests each case
with the catalogue's defaults (plus the overrides, for every case) and times, from the
progress stamps on /orbit_opt/progress:
  global  request -> the first "candidate" message (the DE over chi on the evaluators, audits)
  routes  -> the last job "continuation" message (both dynamics publish their route's stages,
          energy / smoothing / bang-bang, as "continuation" once the route is flown; a DE
          restart, CR3BP only, falls in here: see "rounds")
  nlp     -> the result (the NLP's "nlp" solves, the job's record, the manager's re-check)
and per job: route end, NLP time, NLP solves. The manager's /diagnostics counters (audited
rows, batch time, re-sends) are given as the run's differences. One JSON line per case as it
ends; last line: one JSON object {case: {..., budget_s, within_budget}} (within_budget: a
"success" result in at most budget_s).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LIBEXEC = os.path.join(ROOT, "ros_ws", "install", "orbit_opt_nodes", "lib", "orbit_opt_nodes")

BUDGETS_S = {"paper001-earth-mars": 30.0, "paper001-l1halo-l2halo": 60.0,
             "paper001-circular-l1halo": 300.0, "paper001-gto-l1halo": 360.0,
             "paper001-gtoc3": 900.0}
STATUS = {0: "success", 1: "not_converged", 2: "cancelled", 3: "failed", 4: "invalid_request"}
MANAGER_DIAG = "orbit_opt: de_manager"
# cumulative dispatcher counters (dispatch.py's stats) whose per-run difference is reported.
# The audit's wall time is not among them: the audit round runs inside each batch and only
# its row count (audited_rows) is published, so audit time cannot be read from /diagnostics.
DIAG_COUNTERS = ("batches", "batch_s", "audited_rows", "audit_failures", "redispatched",
                 "lost", "requests", "compute_s")


def start_graph(env, evaluators: int, record: str | None) -> subprocess.Popen:
    rec = ["--no-record"] if record is None else ["--record", record]
    return subprocess.Popen([os.path.join(LIBEXEC, "orbit-opt"), "up", "--evaluators",
                             str(evaluators), *rec], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def stop_graph(up: subprocess.Popen) -> None:
    # `up` stops its nodes itself on SIGINT (up to ~35 s when a node is stuck); they die
    # with it (PR_SET_PDEATHSIG) if it has to be killed
    if up.poll() is not None:
        return
    os.killpg(up.pid, signal.SIGINT)
    try:
        up.wait(60)
    except subprocess.TimeoutExpired:
        os.killpg(up.pid, signal.SIGKILL)
        up.wait(10)


def stamp_s(stamp, fallback: float) -> float:
    t = stamp.sec + stamp.nanosec * 1e-9
    return t if t > 0 else fallback


class Client:
    """One rclpy node spun in a background thread: progress and manager diagnostics recorded
    as they arrive, service calls waited on from the main thread."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from orbit_opt_msgs import msg as M
        from orbit_opt_msgs import srv as S
        self.S = S
        self.node = rclpy.create_node("bench_budgets")
        self.progress = []              # (stamp s, Progress)
        self.diag = (0.0, {})           # (receive time, the manager's latest values)
        self.node.create_subscription(
            M.Progress, "/orbit_opt/progress",
            lambda m: self.progress.append((stamp_s(m.stamp, time.time()), m)),
            QoSProfile(depth=1000, durability=DurabilityPolicy.VOLATILE))
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)
        self.request_cli = self.node.create_client(S.RequestTransfer, "/orbit_opt/request_transfer")
        self.result_cli = self.node.create_client(S.GetResult, "/orbit_opt/get_result")
        self.cancel_cli = self.node.create_client(S.CancelRun, "/orbit_opt/cancel")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        threading.Thread(target=self.executor.spin, daemon=True).start()

    def _on_diag(self, arr):
        for st in arr.status:
            if st.name == MANAGER_DIAG:
                self.diag = (time.time(), {kv.key: kv.value for kv in st.values})

    def call(self, cli, req, timeout=30.0):
        fut = cli.call_async(req)
        end = time.time() + timeout
        while not fut.done() and time.time() < end:
            time.sleep(0.02)
        return fut.result() if fut.done() else None

    def wait_ready(self, evaluators: int, timeout=180.0) -> None:
        # the manager's own count of reachable evaluators, not just their services
        end = time.time() + timeout
        while time.time() < end:
            if float(self.diag[1].get("evaluators_reachable", 0)) >= evaluators and \
                    self.request_cli.service_is_ready() and self.result_cli.service_is_ready():
                time.sleep(2.0)     # the catalogue reaches the manager
                return
            time.sleep(0.2)
        raise RuntimeError(f"graph not ready after {timeout:g} s "
                           f"(manager diagnostics: {self.diag[1] or 'none'})")

    def diag_after(self, t: float, timeout=3.0) -> dict:
        """The manager's counters from a diagnostics message received after t (1 Hz)."""
        end = time.time() + timeout
        while self.diag[0] <= t and time.time() < end:
            time.sleep(0.05)
        return dict(self.diag[1])

    def solve(self, case, overrides, timeout):
        """(t_request, t_result seen, run_id, TransferResult or None, error)."""
        S = self.S
        t_req = time.time()
        resp = self.call(self.request_cli, S.RequestTransfer.Request(problem_name=case,
                                                                     overrides=overrides))
        if resp is None or not resp.accepted:
            return t_req, time.time(), "", None, "request: " + (resp.error if resp else "no answer")
        while time.time() < t_req + timeout:
            r = self.call(self.result_cli, S.GetResult.Request(run_id=resp.run_id), 10.0)
            if r is not None and r.found and r.runs and \
                    r.runs[0].state in ("done", "failed", "cancelled"):
                return t_req, time.time(), resp.run_id, r.result, ""
            time.sleep(0.2)
        # over the client's timeout: the run must not hold the graph for the next case
        self.call(self.cancel_cli, S.CancelRun.Request(run_id=resp.run_id), 10.0)
        return t_req, time.time(), resp.run_id, None, f"timeout after {timeout:g} s (cancelled)"

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()


def rounds_of(mine):
    """Split a run's progress (time order) into rounds: a burst of "candidate" messages
    (one per DE, restarts included) and the job messages after it."""
    rounds = []
    prev = None
    for t, m in mine:
        if m.stage == "candidate":
            if prev != "candidate":
                rounds.append({"t": t, "candidates": 0, "jobs": {}})
            rounds[-1]["candidates"] += 1
        elif rounds and m.stage in ("continuation", "nlp"):
            rounds[-1]["jobs"].setdefault(m.job, []).append((t, m))
        prev = m.stage
    return rounds


def job_split(t_round, msgs) -> dict:
    cont = [(t, m) for t, m in msgs if m.stage == "continuation"]
    nlp = [t for t, m in msgs if m.stage == "nlp"]
    t_cont = cont[-1][0] if cont else None
    return {"source": msgs[0][1].source,
            "route_s": None if t_cont is None else round(t_cont - t_round, 2),
            "route_end": cont[-1][1].note if cont else None,  # e.g. bang_bang, or where it stopped
            "nlp_s": None if t_cont is None or not nlp else round(max(nlp) - t_cont, 2),
            "nlp_solves": len(nlp)}


def split(prog, run_id, t_req, t_res) -> dict:
    """The stage times of one run from its progress stamps."""
    mine = sorted(((t, m) for t, m in prog if m.run_id == run_id), key=lambda x: x[0])
    t_cand = next((t for t, m in mine if m.stage == "candidate"), None)
    t_cont = max((t for t, m in mine if m.stage == "continuation"), default=None)
    t_job = max((t for t, m in mine if m.stage in ("continuation", "nlp")), default=None)
    rounds = rounds_of(mine)
    return {"global_s": None if t_cand is None else round(t_cand - t_req, 2),
            "routes_s": None if None in (t_cand, t_cont) else round(t_cont - t_cand, 2),
            "nlp_s": None if t_cont is None else round(t_res - t_cont, 2),
            "after_jobs_s": None if t_job is None else round(t_res - t_job, 2),
            "rounds": [{"start_s": round(r["t"] - t_req, 2), "candidates": r["candidates"],
                        "jobs": {str(j): job_split(r["t"], msgs)
                                 for j, msgs in sorted(r["jobs"].items())}} for r in rounds]}


def diag_delta(before: dict, after: dict) -> dict:
    out = {}
    for k in DIAG_COUNTERS:
        try:
            out[k] = round(float(after[k]) - float(before[k]), 2)
        except (KeyError, ValueError):
            out[k] = None
    return out


def measure(cl: Client, case, overrides, timeout) -> dict:
    before = cl.diag_after(0.0)
    t_req, t_res, run_id, res, err = cl.solve(case, overrides, timeout)
    after = cl.diag_after(t_res)
    time.sleep(0.3)     # the last progress messages of the run are in
    total = round(t_res - t_req, 2)
    row = {"case": case, "run_id": run_id,
           "status": STATUS.get(res.status, str(res.status)) if res else "timeout",
           "total_s": total, "budget_s": BUDGETS_S[case],
           "within_budget": res is not None and res.status == 0 and total <= BUDGETS_S[case],
           "m_f_kg": None, "evaluations": res.evaluations if res else None,
           "generations": res.generations if res else None,
           "manager_run_s": round(res.wall_time_s, 2) if res else None,
           **split(cl.progress, run_id, t_req, t_res),
           "diagnostics": diag_delta(before, after),
           "error": (res.error if res else err)[:300]}
    if res is not None and res.solution_json:
        row["m_f_kg"] = json.loads(res.solution_json).get("m_f_kg")
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", action="append", default=[], choices=list(BUDGETS_S),
                    help="a case to run (repeatable); default: all")
    ap.add_argument("--evaluators", type=int, default=2)
    ap.add_argument("--override", action="append", default=[])
    ap.add_argument("--timeout", type=float, default=1800.0, help="per request, s")
    ap.add_argument("--no-record", action="store_true", help="the graph without its recorder")
    a = ap.parse_args()
    dom = dict(ROS_DOMAIN_ID=str(100 + os.getpid() % 50), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(dom)      # before rclpy loads: this process joins the graph's domain
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))   # the finally below stops the graph
    record = None if a.no_record else tempfile.mkdtemp(prefix="budgets-runs-")
    import rclpy
    rclpy.init()
    out = {}
    cl = None
    up = start_graph(dict(os.environ), a.evaluators, record)
    try:
        cl = Client()
        cl.wait_ready(a.evaluators)
        for case in BUDGETS_S:
            if a.only and case not in a.only:
                continue
            row = measure(cl, case, a.override, a.timeout)
            mcap = None if record is None else os.path.join(record, f"{row['run_id']}.mcap")
            row.update(evaluators=a.evaluators, overrides=a.override, mcap=mcap)
            out[case] = row
            print(json.dumps(row), flush=True)
    finally:
        if cl is not None:
            cl.close()
        rclpy.try_shutdown()
        stop_graph(up)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
