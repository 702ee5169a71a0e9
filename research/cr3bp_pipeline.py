"""Paper 001's CR3BP cases through the ROS pipeline: from the search space to the verified
optimum, request to result, with the stage times seen on /orbit_opt/progress.

  python research/cr3bp_pipeline.py [CASE] [--evaluators 2] [--override k=v ...]
                                    [--manager-param k:=v ...]

CASE: a catalogue name (default paper001-l1halo-l2halo, Tables 9-10's box, no first guess).
Starts problem_server, de_manager, refiner and the evaluators (ROS_DOMAIN_ID from the pid,
localhost discovery), waits until they are reachable, then times from the request:
  global  request -> the first "candidate" progress message (DE over chi on the evaluators)
  route   first candidate -> last "continuation" message (fuel start, smoothing, bang-bang)
  nlp     -> the result (the NLP over chi, the manager's re-propagation check)
The record is re-propagated once more here (orbit_opt.verify.cr3bp); --save stores it
(store.py format, plus samples and continuation) if it passes. Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import time

from _support import ROOT   # research/_support.py

LIBEXEC = os.path.join(ROOT, "ros_ws", "install", "orbit_opt_nodes", "lib", "orbit_opt_nodes")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default="paper001-l1halo-l2halo")
    ap.add_argument("--evaluators", type=int, default=2)
    ap.add_argument("--override", action="append", default=[])
    ap.add_argument("--manager-param", action="append", default=[],
                    help="de_manager parameter k:=v, e.g. audit_rows:=-1")
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--save", action="store_true",
                    help="store a re-checked result as orbit_opt/solutions/paper001-<case>.json")
    ap.add_argument("--record", default=None,
                    help="write the result's record (solution_json) to this path")
    a = ap.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(100 + os.getpid() % 50),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(ROS_DOMAIN_ID=env["ROS_DOMAIN_ID"], ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    import rclpy
    from orbit_opt_msgs import msg as M
    from orbit_opt_msgs import srv as S
    from orbit_opt.verify.cr3bp import check_record

    def start(exe, *args):
        return subprocess.Popen([os.path.join(LIBEXEC, exe), *args], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)

    mp = [x for kv in a.manager_param for x in ("-p", kv)]
    procs = [start("problem_server"), start("de_manager", *(["--ros-args", *mp] if mp else [])),
             start("refiner")]
    procs += [start("evaluator", "--ros-args", "-r", f"__node:=bench_eval_{k}")
              for k in range(a.evaluators)]
    rclpy.init()
    node = rclpy.create_node("bench_cr3bp_pipeline")
    prog = []
    from rclpy.qos import DurabilityPolicy, QoSProfile
    node.create_subscription(M.Progress, "/orbit_opt/progress",
                             lambda m: prog.append((time.time(), m)),
                             QoSProfile(depth=1000, durability=DurabilityPolicy.VOLATILE))
    try:
        end = time.time() + 120
        while time.time() < end:
            names = dict(node.get_service_names_and_types())
            if "/orbit_opt/request_transfer" in names and sum(
                    1 for n in names if n.endswith("/evaluate_batch")) >= a.evaluators:
                break
            rclpy.spin_once(node, timeout_sec=0.2)
        time.sleep(2.0)   # catalogue and evaluator discovery settle
        cli = node.create_client(S.RequestTransfer, "/orbit_opt/request_transfer")
        cli.wait_for_service(timeout_sec=30)
        t_req = time.time()
        fut = cli.call_async(S.RequestTransfer.Request(problem_name=a.case, overrides=a.override))
        rclpy.spin_until_future_complete(node, fut, timeout_sec=30)
        resp = fut.result()
        if not resp.accepted:
            raise SystemExit(f"request rejected: {resp.error}")
        run_id = resp.run_id
        res_cli = node.create_client(S.GetResult, "/orbit_opt/get_result")
        result = None
        while time.time() < t_req + a.timeout:
            rclpy.spin_once(node, timeout_sec=0.1)
            f = res_cli.call_async(S.GetResult.Request(run_id=run_id))
            rclpy.spin_until_future_complete(node, f, timeout_sec=10)
            if f.result() is not None and f.result().runs[0].state in ("done", "failed", "cancelled"):
                result = f.result().result
                break
            time.sleep(0.2)
        t_res = time.time()
        for _ in range(20):
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for p in procs:
            os.killpg(p.pid, signal.SIGINT)
        for p in procs:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
    mine = [(t, m) for t, m in prog if m.run_id == run_id]
    t_cand = min((t for t, m in mine if m.stage == "candidate"), default=None)
    t_cont = max((t for t, m in mine if m.stage == "continuation"), default=None)
    names = {0: "success", 1: "not_converged", 2: "cancelled", 3: "failed", 4: "invalid_request"}
    out = {"case": a.case, "evaluators": a.evaluators, "overrides": a.override,
           "manager_params": a.manager_param,
           "status": names.get(result.status, str(result.status)) if result else "timeout",
           "total_s": round(t_res - t_req, 2),
           "global_s": None if t_cand is None else round(t_cand - t_req, 2),
           "route_s": None if (t_cand is None or t_cont is None) else round(t_cont - t_cand, 2),
           "nlp_and_check_s": None if t_cont is None else round(t_res - t_cont, 2),
           "evaluations": result.evaluations if result else None,
           "nlp_evaluations": sum(1 for _, m in mine if m.stage == "nlp"),
           "error": result.error if result else ""}
    if result is not None and result.solution_json:
        rec = json.loads(result.solution_json)
        out.update(m_f_kg=rec["m_f_kg"], tof_days=rec["tof_days"], chi=rec["chi"],
                   switches=len(rec["switch_times"]),
                   gradient_scaled_kg=rec.get("gradient_scaled_kg"),
                   recheck=check_record(rec) or "ok")
        dep = rec.get("departure", {})
        out["departure"] = {k: dep[k] for k in ("type", "omega", "omega_energy", "dv0_km_s",
                                                "dv0_direction", "omega_energy_no_kick",
                                                "omega_no_kick") if k in dep}
        if "spiral" in rec:
            out["tau_s"] = rec["spiral"]["duration"]
            out["total_days"] = rec.get("total_days")
        if a.record:
            with open(a.record, "w") as f:
                json.dump(rec, f, indent=1)
            out["record"] = a.record
        if a.save and out["recheck"] == "ok":
            from orbit_opt.cr3bp import store
            rec["pipeline"] = {"command": "research/cr3bp_pipeline.py", "total_s": out["total_s"],
                               "overrides": a.override, "evaluators": a.evaluators}
            out["saved"] = store.save(a.case.removeprefix("paper001-"), rec)
    for t, m in mine:
        if m.stage == "candidate":
            print(f"candidate {m.index}: {dict(zip(m.names, [round(v, 5) for v in m.values]))}")
    print(f"{a.case}: {out['status']} in {out['total_s']} s (global {out['global_s']} s, route "
          f"{out['route_s']} s, NLP + check {out['nlp_and_check_s']} s)"
          + (f", m_f {out['m_f_kg']:.4f} kg" if "m_f_kg" in out else f": {out['error']}"))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
