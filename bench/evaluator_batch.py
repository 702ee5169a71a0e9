"""J_mod evaluations/s per core: scalar heyoka (TransferEvaluator.batch) vs SIMD batch mode
(propagate_batch.BatchEvaluator), the same rows through both, alternated in one process.

  python bench/evaluator_batch.py [--n 1000] [--near 200] [--rounds 3] [--tol 1e-10]
                                  [--batch-size 4] [--block 250] [--chunks 10,25,100]

Rows: random in the paper000-global DE bounds (seed 0, as bench/evaluator.py) and near-optimal
ones (the stored solution perturbed by 1e-4 of each bound width, plus the solution itself).
Agreement (untimed pass): status and switch-count mismatches, max |J_mod diff| (absolute and
relative) over rows both call OK. Timing: each round runs scalar, batch (exact t_f limit per
lane), batch (t_f as a terminal event, lanes refilled at once) on all rows, block by block
(--block rows) with the variants in a rotating order within each block, so that load from
other processes on the shared machine hits all alike; rates (per wall second
and per CPU second of this process, the latter less sensitive to a shared machine) are medians
over rounds. The load average is printed before and after, and the hypervisor's CPU steal share
during the run (on this VM absolute rates swing ~3x with it; the ratios hold). Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import time

import numpy as np

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue, solutions
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.equinoctial.batch_cost import BatchEvaluator
from orbit_opt.propagation.equinoctial_batch import default_batch_size


def near_optimal(problem, n, rng):
    recs = [r for r in solutions.load_all() if r["problem"] == problem.name]
    if not recs:
        return np.empty((0, 8))
    base = equinoctial_store.chi_of(recs[0])
    width = np.array(problem.upper) - np.array(problem.lower)
    rows = np.clip(base + 1e-4 * width * rng.standard_normal((n, 8)), problem.lower, problem.upper)
    return np.vstack([base, rows])


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "load average: " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def cpu_times():
    """(total, steal) jiffies of all CPUs from /proc/stat (None if unavailable)."""
    try:
        with open("/proc/stat") as fh:
            f = [int(x) for x in fh.readline().split()[1:]]
        return sum(f), f[7]
    except (OSError, IndexError, ValueError):
        return None


def agreement(ev, bev, rows):
    Js, _, Ss = ev.batch_scalar(rows)
    Jb, _, Sb = bev.batch(rows)
    _, rb = bev.propagate_rows(rows)
    sw_mis = 0
    for k, row in enumerate(rows):
        a = ev.evaluate(row)
        b = rb[k]
        na = len(a.arcs)
        nb = len(b.arcs) if b is not None else 0
        sw_mis += int(na != nb)
    ok = (Ss == 0) & (Sb == 0)
    dJ = np.abs(Js - Jb)
    return {
        "rows": int(len(rows)),
        "ok_rows": int(ok.sum()),
        "status_mismatches": int((Ss != Sb).sum()),
        "switch_count_mismatches": int(sw_mis),
        "max_abs_J_diff": float(dJ[ok].max()) if ok.any() else 0.0,
        "max_rel_J_diff": float((dJ[ok] / np.abs(Js[ok])).max()) if ok.any() else 0.0,
        "max_abs_J_diff_all_rows": float(dJ.max()),
        "J_min_ok": float(Js[ok].min()) if ok.any() else None,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--near", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--tol", type=float, default=1e-10)
    ap.add_argument("--batch-size", type=int, default=0)
    ap.add_argument("--block", type=int, default=250,
                    help="rows per timed block; blocks alternate between the variants")
    ap.add_argument("--chunks", default="10,25,100",
                    help="rows per batch() call for the chunked-rate check ('' = skip)")
    args = ap.parse_args()
    p = catalogue.builtin("paper000-global")
    rng = np.random.default_rng(0)
    random_rows = rng.uniform(p.lower, p.upper, size=(args.n, 8))
    near_rows = near_optimal(p, args.near, rng)
    bs = args.batch_size or default_batch_size()
    load_before = uptime()
    print("before:", load_before, flush=True)
    jiffies0 = cpu_times()

    t = time.perf_counter()
    ev = TransferEvaluator(p, tol=args.tol)
    variants = {
        "scalar": ev.batch,
        "batch_exact_tf": BatchEvaluator(ev, batch_size=bs, stop_event=False).batch,
        "batch_tf_event": BatchEvaluator(ev, batch_size=bs, stop_event=True).batch,
    }
    build_s = time.perf_counter() - t
    for f in variants.values():
        f(random_rows[:8])   # warm-up

    out = {"problem": p.name, "tol": args.tol, "batch_size": bs, "n_random": args.n,
           "n_near": int(len(near_rows)), "build_s": build_s, "load_before": load_before}
    # --- agreement (untimed) -------------------------------------------------------------------
    for name in ("batch_exact_tf", "batch_tf_event"):
        bev = variants[name].__self__
        for label, rows in (("random", random_rows), ("near", near_rows)):
            if len(rows):
                a = agreement(ev, bev, rows)
                out[f"agree_{name}_{label}"] = a
                print(f"agreement {name:15s} {label:6s}: {a['status_mismatches']} status / "
                      f"{a['switch_count_mismatches']} switch-count mismatches in "
                      f"{a['rows']} rows; "
                      f"max |dJ| {a['max_abs_J_diff']:.2e} (rel {a['max_rel_J_diff']:.2e}) over "
                      f"{a['ok_rows']} OK rows", flush=True)
    # --- yardstick: the scalar evaluator against itself with every chi moved by one ulp ---------
    for label, rows in (("random", random_rows), ("near", near_rows)):
        if len(rows):
            Js, _, Ss = ev.batch_scalar(rows)
            Ju, _, Su = ev.batch_scalar(np.nextafter(rows, np.inf))
            ok = (Ss == 0) & (Su == 0)
            dJ = np.abs(Js - Ju)[ok]
            out[f"scalar_one_ulp_{label}"] = {
                "status_mismatches": int((Ss != Su).sum()),
                "max_abs_J_diff": float(dJ.max()) if ok.any() else 0.0,
                "max_rel_J_diff": float((dJ / np.abs(Js[ok])).max()) if ok.any() else 0.0}
            u = out[f"scalar_one_ulp_{label}"]
            print(f"yardstick scalar(chi) vs scalar(chi + 1 ulp) {label:6s}: "
                  f"{u['status_mismatches']} status mismatches; max |dJ| {u['max_abs_J_diff']:.2e} "
                  f"(rel {u['max_rel_J_diff']:.2e})", flush=True)
    # --- timing, alternated ----------------------------------------------------------------------
    names = list(variants)
    for label, rows in (("random", random_rows), ("near", near_rows)):
        if not len(rows):
            continue
        rates = {k: [] for k in names}
        cpu_rates = {k: [] for k in names}
        for r in range(args.rounds):
            wall = dict.fromkeys(names, 0.0)
            cpu = dict.fromkeys(names, 0.0)
            # blocks of rows, each through every variant in a rotating order: load changes on
            # the shared machine hit all variants alike
            for b, i in enumerate(range(0, len(rows), args.block)):
                block = rows[i:i + args.block]
                o = (r + b) % len(names)
                for k in names[o:] + names[:o]:
                    t, c = time.perf_counter(), time.process_time()
                    variants[k](block)
                    wall[k] += time.perf_counter() - t
                    cpu[k] += time.process_time() - c
            out.setdefault("load_1min_samples", []).append(round(os.getloadavg()[0], 2))
            for k in names:
                rates[k].append(len(rows) / wall[k])
                cpu_rates[k].append(len(rows) / cpu[k])
        for k in names:
            out[f"{label}_{k}_evals_per_s"] = float(np.median(rates[k]))
            out[f"{label}_{k}_evals_per_s_rounds"] = [round(x, 1) for x in rates[k]]
            out[f"{label}_{k}_evals_per_cpu_s"] = float(np.median(cpu_rates[k]))
            out[f"{label}_{k}_evals_per_cpu_s_rounds"] = [round(x, 1) for x in cpu_rates[k]]
        for unit, key in (("wall", "evals_per_s"), ("cpu", "evals_per_cpu_s")):
            sc = out[f"{label}_scalar_{key}"]
            print(f"{label:6s} ({len(rows)} rows, median of {args.rounds} rounds, per {unit} s): "
                  + ", ".join(f"{k} {out[f'{label}_{k}_{key}']:.0f}/s"
                              + (f" (x{out[f'{label}_{k}_{key}'] / sc:.2f})"
                                 if k != 'scalar' else "")
                              for k in names), flush=True)
    # --- batch rate when rows come in small chunks (lanes drain at each chunk's end) -------------
    if args.chunks:
        for c in [int(x) for x in args.chunks.split(",") if x]:
            for k in ("scalar", "batch_tf_event"):
                t = time.process_time()
                for i in range(0, len(random_rows), c):
                    variants[k](random_rows[i:i + c])
                out[f"chunk{c}_{k}_evals_per_cpu_s"] = len(random_rows) / (time.process_time() - t)
            sc_r = out[f"chunk{c}_scalar_evals_per_cpu_s"]
            bt_r = out[f"chunk{c}_batch_tf_event_evals_per_cpu_s"]
            print(f"chunks of {c:4d} rows (per cpu s): scalar {sc_r:.0f}/s, "
                  f"batch_tf_event {bt_r:.0f}/s (x{bt_r / sc_r:.2f})", flush=True)
    out["load_after"] = uptime()
    jiffies1 = cpu_times()
    if jiffies0 and jiffies1 and jiffies1[0] > jiffies0[0]:
        # time the hypervisor gave to other guests: absolute rates on this VM swing with it
        out["steal_share"] = (jiffies1[1] - jiffies0[1]) / (jiffies1[0] - jiffies0[0])
    print("after:", out["load_after"],
          f"; CPU steal during the run {100 * out.get('steal_share', float('nan')):.0f} %",
          flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
