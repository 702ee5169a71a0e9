"""GTOC3 (paper 001 section 4.4): is the global stage's miss a matter of its model or of its
exploration?

Two studies, both on Table 4's box (multileg.chi_bounds) with the pipeline's own pieces:

  de      the global stage's DE alone (search.de.DifferentialEvolution, DE/best/1/exp, F 0.8,
          CR 0.7) over the energy model of the rows (interplanetary.work.energy_rows), for
          --generations generations of --population; per generation the best energy m_f and
          its bound-normalised distance to Table 4's chi; then the pipeline's cold route
          (multileg.solve_at) at the --route-top best rows at least 0.1 apart.
  around  the cold route at --n random points at each --radius (bound-normalised, r_p kept
          on its lower bound, where Table 4's optimum sits) around Table 4's chi: how wide its
          fuel basin is, and what the energy model says there.

  python research/gtoc3_exploration.py de [--seed 1] [--population 16] [--generations 30]
                                          [--route-top 8] [--processes 2]
  python research/gtoc3_exploration.py around [--radius 0.02 --radius 0.05 ...] [--n 10]
                                              [--seed 7] [--processes 2]

Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np

from orbit_opt import catalogue
from orbit_opt.interplanetary import cases, multileg
from orbit_opt.interplanetary.work import energy_rows
from orbit_opt.search.de import DifferentialEvolution

NAME = "paper001-gtoc3"
TABLE4 = np.array(cases.PAPER_SOLUTIONS[NAME]["chi"], float)


def _box():
    b = np.array(multileg.chi_bounds(cases.by_name(NAME)), float)
    return b[:, 0], b[:, 1]


def _energy(chi):
    return energy_rows(catalogue.builtin(NAME), [chi])[0].tolist()


def _route(chi):
    pb = cases.by_name(NAME)
    chi = np.asarray(chi, float)
    if multileg.mission_days(pb, chi) > pb.max_mission_days:
        return {"chi": chi.tolist(), "law": "over the mission limit"}
    t = time.perf_counter()
    s = multileg.solve_at(pb, chi)
    return {"chi": chi.tolist(), "energy_m_f_kg": s.energy_m_f_kg,
            "route_m_f_kg": s.m_f_kg if s.converged else None,
            "law": s.law if s.converged else "failed", "p_max": s.p_max,
            "switches": len(s.switch_times_s), "wall_s": time.perf_counter() - t}


def de_study(args, pool) -> dict:
    lo, hi = _box()
    de = DifferentialEvolution(lo, hi, population=args.population, f=0.8, cr=0.7,
                               max_generations=args.generations, tolerance=-np.inf,
                               stagnation_window=args.generations + 1, seed=args.seed)
    rows, t = [], time.perf_counter()

    def batch(chis):
        out = np.array(pool.map(_energy, list(chis)))
        costs = np.where(out[:, 1] > 0, -out[:, 0], 1.0)
        rows.extend(zip(np.asarray(chis).tolist(), costs.tolist()))
        return costs

    history = []
    for gen in de.iterate(batch):
        best = de.population[int(np.argmin(de.costs))]
        d = float(np.linalg.norm((best - TABLE4) / (hi - lo)))
        history.append({"generation": gen.index, "best_energy_m_f_kg": -gen.best_cost,
                        "distance_to_table4": d, "wall_s": time.perf_counter() - t})
        print(json.dumps(history[-1]), flush=True)
    dist = [float(np.linalg.norm((np.array(r) - TABLE4) / (hi - lo))) for r, _ in rows]
    top = []
    for r, c in sorted(rows, key=lambda x: x[1]):
        if c < 0 and all(np.linalg.norm((np.array(r) - np.array(o)) / (hi - lo)) > 0.1
                         for o in top):
            top.append(r)
        if len(top) == args.route_top:
            break
    routes = list(pool.map(_route, top))
    for r in routes:
        print(json.dumps(r), flush=True)
    return {"study": "de", "seed": args.seed, "population": args.population,
            "generations": args.generations, "rows": len(rows), "history": history,
            "nearest_row_to_table4": min(dist), "routes_of_top_rows": routes}


def around_study(args, pool) -> dict:
    lo, hi = _box()
    rng = np.random.default_rng(args.seed)
    pts = []
    for r in args.radius:
        for _ in range(args.n):
            d = rng.normal(size=len(TABLE4) - 1)
            d /= np.linalg.norm(d)
            x = TABLE4.copy()
            x[:-1] = np.clip(TABLE4[:-1] + r * d * (hi[:-1] - lo[:-1]), lo[:-1], hi[:-1])
            pts.append(x)
    out = list(pool.map(_route, pts))
    summary = []
    for k, r in enumerate(args.radius):
        part = out[k * args.n:(k + 1) * args.n]
        m = [p["route_m_f_kg"] for p in part if p.get("route_m_f_kg")]
        e = [x for x in (p.get("energy_m_f_kg") for p in part)
             if x is not None and np.isfinite(x)]
        summary.append({"radius": r, "points": len(part),
                        "over_limit": sum(p["law"] == "over the mission limit" for p in part),
                        "failed": sum(p["law"] == "failed" for p in part),
                        "bang_bang": sum(p["law"] == "bang_bang" for p in part),
                        "smoothed": sum(p["law"] == "fuel_exp" for p in part),
                        "route_m_f_kg_min": min(m, default=None),
                        "route_m_f_kg_max": max(m, default=None),
                        "routes_at_least_1605_kg": sum(x >= 1605.0 for x in m),
                        "energy_m_f_kg_max": max(e, default=None)})
        print(json.dumps(summary[-1]), flush=True)
    return {"study": "around", "seed": args.seed, "summary": summary, "points": out}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("study", choices=["de", "around"])
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--population", type=int, default=16)
    ap.add_argument("--generations", type=int, default=30)
    ap.add_argument("--route-top", type=int, default=8)
    ap.add_argument("--radius", type=float, action="append")
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    if args.seed is None:
        args.seed = 1 if args.study == "de" else 7
    args.radius = args.radius or [0.02, 0.05, 0.1, 0.2]
    t = time.perf_counter()
    with mp.get_context("fork").Pool(args.processes) as pool:
        out = (de_study if args.study == "de" else around_study)(args, pool)
    out["wall_s"] = time.perf_counter() - t
    print(json.dumps(out, default=float))


if __name__ == "__main__":
    main()
