"""GTOC3 (paper 001 section 4.4) over its search box: how well the global stage's cheap model
(the energy-optimal m_f) ranks the fuel-optimal one, and what the route reaches per row.

Rows: a scrambled Sobol sample of Table 4's box (chi_bounds; rows over the 10-year mission
limit are dropped before solving, as the DE counts them failed), plus named points
(--point NAME=v1,...,v10, e.g. Table 4's chi). Per row the pipeline's cold route
(multileg.solve_at: energy, fuel start p = 2, smoothing, exact bang-bang) gives the energy
m_f, the p = 2 m_f, the route's last m_f and law, and the wall time. Reported: Spearman rank
correlation of the energy and of the p = 2 m_f with the route's m_f over the rows where all
converged, and the route's best rows.

  python research/gtoc3_landscape.py [--n 32] [--seed 1] [--processes 2] [--point NAME=...]

e.g. --point table4=6566.1,580,641.2,440.8,567.1,682.1,88.1,320,294.8,6678.137 (Table 4's chi,
r_p at r_p,min).

Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np
from scipy.stats import qmc, spearmanr

from orbit_opt.interplanetary import cases as catalogue, multileg


def _row(args):
    name, chi = args
    pb = catalogue.by_name("paper001-gtoc3")
    t = time.perf_counter()
    try:
        sol = multileg.solve_at(pb, np.asarray(chi, float))
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        return {"name": name, "chi": list(chi), "error": str(exc)[:200],
                "wall_s": time.perf_counter() - t}
    start = next((s for s in sol.stages if s.stage == "start"), None)
    last_smooth = [s for s in sol.stages if s.stage == "smooth" and s.converged]
    return {"name": name, "chi": list(map(float, chi)), "energy_m_f_kg": sol.energy_m_f_kg,
            "p2_m_f_kg": None if start is None or not start.converged else start.m_f_kg,
            "smooth_p_max": last_smooth[-1].p if last_smooth else None,
            "route_m_f_kg": sol.m_f_kg if sol.converged else None, "law": sol.law,
            "switches": len(sol.switch_times_s), "wall_s": time.perf_counter() - t}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=32, help="Sobol rows (a power of 2)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--point", action="append", default=[], help="NAME=v1,...,v10")
    args = ap.parse_args()
    pb = catalogue.by_name("paper001-gtoc3")
    lo, hi = np.array(multileg.chi_bounds(pb), float).T
    u = qmc.Sobol(len(lo), scramble=True, seed=args.seed).random(args.n)
    sample = [(f"sobol{k}", lo + x * (hi - lo)) for k, x in enumerate(u)]
    rows = [r for r in sample if multileg.mission_days(pb, r[1]) <= pb.max_mission_days]
    dropped = len(sample) - len(rows)
    for p in args.point:
        name, vals = p.split("=")
        rows.append((name, [float(v) for v in vals.split(",")]))
    t = time.perf_counter()
    with mp.get_context("fork").Pool(args.processes) as pool:
        out = []
        for r in pool.imap(_row, rows):
            out.append(r)
            print(json.dumps({k: r.get(k) for k in ("name", "energy_m_f_kg", "p2_m_f_kg",
                                                    "route_m_f_kg", "law", "wall_s")},
                             default=float), flush=True)
    ok = [r for r in out if r.get("route_m_f_kg") and r.get("energy_m_f_kg") and r.get("p2_m_f_kg")]
    route = [r["route_m_f_kg"] for r in ok]
    rep = {"rows": len(out), "dropped_over_mission": int(dropped), "converged_all": len(ok),
           "bang_bang": sum(r.get("law") == "bang_bang" and r.get("route_m_f_kg") is not None
                            for r in out),
           "spearman_energy_route": float(spearmanr([r["energy_m_f_kg"] for r in ok], route)[0])
           if len(ok) > 2 else None,
           "spearman_p2_route": float(spearmanr([r["p2_m_f_kg"] for r in ok], route)[0])
           if len(ok) > 2 else None,
           "best_by_route": sorted(({"name": r["name"], "route_m_f_kg": r["route_m_f_kg"],
                                     "energy_m_f_kg": r["energy_m_f_kg"], "law": r["law"]}
                                    for r in ok), key=lambda d: -d["route_m_f_kg"])[:5],
           "row_wall_s_median": float(np.median([r["wall_s"] for r in out])),
           "wall_s": time.perf_counter() - t, "results": out}
    print(json.dumps(rep, default=float))


if __name__ == "__main__":
    main()
