"""Evaluations per second: the core alone vs through the ROS pipeline with 1 and 2 evaluators;
and the two routes to paper000-global's extremal side by side, request to result.

  python bench/pipeline.py [--generations 40] [--routes]

Rates: the same DE run (paper000-global, method=ihm, seed 1, refinement off) three times:
in-process on one core, then through de_manager with 1 and with 2 evaluator nodes, taken
between the first and the last generation's Convergence message (start-up excluded).
--routes: method=continuation, then method=ihm (the paper's DE, N 100, F 0.8, CR 0.7, seed 1,
3000 generations, refinement.stop_at_first_extremal=true), each through de_manager + refiner
with 2 evaluators; wall time from the request to the result, x7f, status. Last line: JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
from orbit_opt import catalogue
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.search.de import DifferentialEvolution

LIBEXEC = os.path.join(ROOT, "ros_ws", "install", "orbit_opt_nodes", "lib", "orbit_opt_nodes")


def core_rate(p, generations):
    ev = TransferEvaluator(p)
    de = DifferentialEvolution(p.lower, p.upper, population=p.de.population, f=p.de.f,
                               cr=p.de.cr, max_generations=generations, seed=p.de.seed)
    marks = []
    for gen in de.iterate(lambda rows: ev.batch(rows)[0]):
        marks.append((time.perf_counter(), gen.evaluations))
    (t0, e0), (t1, e1) = marks[0], marks[-1]
    return (e1 - e0) / (t1 - t0), gen.best_cost


def pipeline_rate(n_evaluators, overrides, env, refiner=False):
    import rclpy
    from orbit_opt_msgs import msg as M
    from orbit_opt_msgs import srv as S
    procs = [subprocess.Popen([os.path.join(LIBEXEC, "de_manager")], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    for k in range(n_evaluators):
        procs.append(subprocess.Popen([os.path.join(LIBEXEC, "evaluator"), "--ros-args", "-r",
                                       f"__node:=bench_eval_{k}"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
    if refiner:
        procs.append(subprocess.Popen([os.path.join(LIBEXEC, "refiner")], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
    rclpy.init()
    node = rclpy.create_node("bench_pipeline")
    conv = []
    node.create_subscription(M.Convergence, "/orbit_opt/convergence", conv.append, 1000)
    try:
        end = time.time() + 60
        while time.time() < end:
            names = dict(node.get_service_names_and_types())
            if "/orbit_opt/request_transfer" in names and sum(
                    1 for n in names if n.endswith("/evaluate_batch")) >= n_evaluators:
                break
            rclpy.spin_once(node, timeout_sec=0.2)
        cli = node.create_client(S.RequestTransfer, "/orbit_opt/request_transfer")
        cli.wait_for_service(timeout_sec=30)
        fut = cli.call_async(S.RequestTransfer.Request(problem_name="paper000-global",
                                                       overrides=overrides))
        rclpy.spin_until_future_complete(node, fut, timeout_sec=30)
        t_request = time.time()
        run_id = fut.result().run_id
        res_cli = node.create_client(S.GetResult, "/orbit_opt/get_result")
        while True:
            rclpy.spin_once(node, timeout_sec=0.1)
            f = res_cli.call_async(S.GetResult.Request(run_id=run_id))
            rclpy.spin_until_future_complete(node, f, timeout_sec=10)
            if f.result().runs[0].state in ("done", "failed", "cancelled"):
                result = f.result().result
                wall = time.time() - t_request
                break
            time.sleep(0.5)
        for _ in range(10):
            rclpy.spin_once(node, timeout_sec=0.05)
        mine = [c for c in conv if c.run_id == run_id]
        if refiner:
            return wall, result
        a, b = mine[0], mine[-1]
        return (b.evaluations - a.evaluations) / (b.elapsed_s - a.elapsed_s), result
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for p in procs:
            os.killpg(p.pid, signal.SIGINT)
        for p in procs:
            p.wait(20)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--routes", action="store_true", help="also both full routes, side by side")
    args = ap.parse_args()
    p = catalogue.builtin("paper000-global")
    overrides = ["method=ihm", f"de.max_generations={args.generations}", "refinement.enabled=false",
                 "de.stagnation_window=100000"]
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(ROS_DOMAIN_ID=env["ROS_DOMAIN_ID"],
                      ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    core, core_best = core_rate(p.with_overrides(overrides), args.generations)
    print(f"core alone, one process: {core:.0f} evaluations/s", flush=True)
    one, r1 = pipeline_rate(1, overrides, env)
    print(f"pipeline, 1 evaluator:   {one:.0f} evaluations/s", flush=True)
    two, r2 = pipeline_rate(2, overrides, env)
    print(f"pipeline, 2 evaluators:  {two:.0f} evaluations/s", flush=True)
    same = list(r1.parameters) == list(r2.parameters) and r1.j_mod == r2.j_mod
    out = {"generations": args.generations, "population": p.de.population,
           "core_evals_per_s": core, "pipeline_1_evals_per_s": one,
           "pipeline_2_evals_per_s": two, "overhead_1_vs_core": 1 - one / core,
           "speedup_2_vs_1": two / one, "identical_results": same}
    if args.routes:
        names = {0: "success", 1: "not_converged"}
        for route, ov in (("continuation", ["method=continuation"]),
                          ("ihm", ["method=ihm", "de.stagnation_window=3000",
                                   "refinement.stop_at_first_extremal=true"])):
            wall, r = pipeline_rate(2, ov, env, refiner=True)
            out[f"route_{route}"] = {"wall_s": wall, "status": names.get(r.status, str(r.status)),
                                     "x7f": r.x7f, "tf_s": r.tf_s, "J_mod": r.j_mod,
                                     "max_residual": max(map(abs, r.residuals), default=None),
                                     "evaluations": r.evaluations}
            print(f"route {route}: {wall:.1f} s to result, {out[f'route_{route}']['status']}, "
                  f"x7f {r.x7f:.5f}, t_f {r.tf_s:.1f} s", flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    sys.exit(main())
