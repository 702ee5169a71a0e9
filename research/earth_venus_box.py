"""Earth-Venus (paper 001 section 4.2) over Table 2's whole box: where are the maxima of m_f?

The four free points do not change the optimum (dJ/dt_i = 0), so the box is effectively two
dimensional: the departure epoch t0 in [2000, 2110] MJD2000 and the total time of flight
T in [800, 1170] d (the sum of the five legs' bounds). This study

  1. scans m_f(t0) at fixed T levels with the chain's fixed-chi solve (multileg.ChainEvaluator,
     warm-started along t0; the legs split in the stored solution's proportions, inside each
     leg's bounds), one process per T level;
  2. runs the chain NLP over the whole chi (multileg.optimise) from every local maximum of
     each scan, and reports the optima found, verified by the independent check.

  python research/earth_venus_box.py [--dt0 2.5] [--levels 850,1000,1150] [--top 6]
                                     [--maxiter 40] [--processes 2]

Last line: one JSON object {scan: {T: [[t0, m_f], ...]}, optima: [...], best: {...}}.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time

import numpy as np

from orbit_opt import catalogue, solutions
from orbit_opt.interplanetary import multileg
from orbit_opt.verify.interplanetary import check_record

CASE = "paper001-earth-venus"


def _problem():
    return catalogue.builtin(CASE).interplanetary


def split(ip, t0: float, total: float) -> np.ndarray:
    """chi at (t0, total TOF): the stored solution's leg proportions, clipped into each
    leg's bounds and rescaled to the total."""
    rec = solutions.stored(CASE)
    legs = np.array([leg["t1_mjd2000"] - leg["t0_mjd2000"] for leg in rec["legs"]])
    lo = np.array([b[0] for b in ip.tof_bounds_days])
    hi = np.array([b[1] for b in ip.tof_bounds_days])
    tof = legs * total / legs.sum()
    for _ in range(20):                 # push what a bound cuts off onto the free legs
        tof = np.clip(tof, lo, hi)
        free = (tof > lo) & (tof < hi)
        gap = total - tof.sum()
        if abs(gap) < 1e-9 or not free.any():
            break
        tof[free] += gap * tof[free] / tof[free].sum()
    return np.r_[t0, tof]


def scan(args):
    total, t0s = args
    ip = _problem()
    ev = multileg.ChainEvaluator(ip)
    out = []
    for t0 in t0s:
        t = time.time()
        try:
            s = ev.solve(split(ip, t0, total), warm=True)
            m = s.m_f_kg if s.converged and s.law == "bang_bang" else float("nan")
        except Exception as exc:  # noqa: BLE001 - a failed point is a gap in the scan
            m = float("nan")
            print(f"T {total}: t0 {t0}: {type(exc).__name__}: {exc}", file=sys.stderr)
        out.append((float(t0), float(m)))
        print(f"T {total:7.1f}  t0 {t0:8.2f}  m_f {m:.4f}  {time.time() - t:5.1f} s", flush=True)
    return total, out


def local_maxima(points):
    ms = [m for _, m in points]
    return [points[k] for k in range(len(points)) if np.isfinite(ms[k])
            and (k == 0 or not np.isfinite(ms[k - 1]) or ms[k] >= ms[k - 1])
            and (k == len(points) - 1 or not np.isfinite(ms[k + 1]) or ms[k] >= ms[k + 1])]


def optimise(args):
    chi, maxiter = args
    ip = _problem()
    t = time.time()
    try:
        opt = multileg.optimise(ip, np.asarray(chi), evaluator=multileg.ChainEvaluator(ip),
                                maxiter=maxiter)
    except Exception as exc:  # noqa: BLE001
        return {"start": list(chi), "error": f"{type(exc).__name__}: {exc}"}
    sol = opt.solution
    row = {"start": [float(x) for x in chi], "chi": [float(x) for x in opt.chi],
           "m_f_kg": float(opt.m_f_kg), "law": sol.law, "converged": bool(sol.converged),
           "active_bounds": opt.active_bounds, "message": opt.message,
           "wall_s": round(time.time() - t, 1)}
    if sol.converged and sol.law == "bang_bang":
        rec = multileg.solution_record(ip, opt.chi, sol)
        row["check"] = check_record(rec) or "ok"
    print(json.dumps(row), flush=True)
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dt0", type=float, default=2.5)
    ap.add_argument("--levels", default="850,1000,1150")
    ap.add_argument("--top", type=int, default=6)
    ap.add_argument("--maxiter", type=int, default=40)
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    ip = _problem()
    lo, hi = ip.t0_bounds_mjd2000
    t0s = np.arange(lo, hi + 1e-9, args.dt0)
    levels = [float(x) for x in args.levels.split(",")]
    ctx = mp.get_context("fork")
    with ctx.Pool(args.processes) as pool:
        scans = dict(pool.map(scan, [(T, t0s) for T in levels]))
        starts = sorted(((m, t0, T) for T, pts in scans.items() for t0, m in local_maxima(pts)),
                        reverse=True)[:args.top]
        optima = pool.map(optimise, [(split(ip, t0, T), args.maxiter) for _, t0, T in starts])
    good = [o for o in optima if o.get("check") == "ok"]
    best = max(good, key=lambda o: o["m_f_kg"]) if good else None
    print(json.dumps({"scan": {str(T): pts for T, pts in scans.items()}, "optima": optima,
                      "best": best}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
