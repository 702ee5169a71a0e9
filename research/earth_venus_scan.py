"""Earth-Venus (paper 001 section 4.2) over Table 2's whole box: the route solved on a grid of
(t0, total TOF), to see the landscape's basins before any local NLP.

  python research/earth_venus_scan.py [--t0-step 10] [--fractions 0,0.2,0.4,0.6,0.8,1]
                                      [--processes 2]

The four free points make the legs' split irrelevant to the optimum (the costate gradient is
the same for every leg: docs/results/paper001.md), so each grid point takes every leg at the
same fraction f of its bounds: TOF_i = lo_i + f (hi_i - lo_i). Per point: m_f of the bang-bang
route (multileg.solve_at, its own energy start), law, switches, wall time; points whose route
fails are listed as such. Last line: JSON with the grid and its best points.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np


def _solve(point):
    from orbit_opt.interplanetary import cases as catalogue, multileg
    pb = catalogue.by_name("earth-venus")
    t = time.perf_counter()
    try:
        sol = multileg.solve_at(pb, np.array(point, float))
        out = dict(m_f_kg=float(sol.m_f_kg) if sol.converged else None, law=sol.law,
                   converged=bool(sol.converged), switches=len(sol.switch_times_s))
    except Exception as e:     # a failed route is a point of the landscape too
        out = dict(m_f_kg=None, converged=False, error=f"{type(e).__name__}: {e}"[:200])
    out.update(chi=[float(x) for x in point], wall_s=round(time.perf_counter() - t, 2))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t0-step", type=float, default=10.0)
    ap.add_argument("--fractions", default="0,0.2,0.4,0.6,0.8,1")
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    from orbit_opt.interplanetary import cases as catalogue, multileg
    pb = catalogue.by_name("earth-venus")
    bounds = multileg.chi_bounds(pb)
    (t_lo, t_hi), legs = bounds[0], bounds[1:]
    t0s = np.arange(t_lo, t_hi + 1e-9, args.t0_step)
    fracs = [float(f) for f in args.fractions.split(",")]
    points = [[t0] + [lo + f * (hi - lo) for lo, hi in legs] for f in fracs for t0 in t0s]
    t = time.perf_counter()
    with mp.get_context("fork").Pool(args.processes) as pool:
        rows = []
        for r in pool.imap(_solve, points):
            rows.append(r)
            print(json.dumps(r), flush=True)
    ok = [r for r in rows if r["m_f_kg"] is not None and r.get("law") == "bang_bang"]
    best = sorted(ok, key=lambda r: -r["m_f_kg"])[:5]
    print(json.dumps({"names": multileg.chi_names(pb), "fractions": fracs,
                      "t0_mjd2000": t0s.tolist(), "points": len(rows), "solved": len(ok),
                      "wall_s": round(time.perf_counter() - t, 1), "best": best,
                      "grid": rows}))


if __name__ == "__main__":
    main()
