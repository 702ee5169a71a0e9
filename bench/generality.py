"""Generality test bed: the default search against a multistart, on transfers not the paper's.

Five paper 001-type transfers, each built from a catalogue case plus overrides, as a user
would build it. Does the pipeline's default search come within GAP_KG (0.05 kg) of the best
verified optimum that a longer multistart finds?

Each problem runs strategies.solve_local (the same numbers as the ROS pipeline) with its
default search settings ("default"), then with search.seed=K for K = 2..N ("seed"), and with
--wide also with the default's population doubled ("wide"). A run counts only when it
converged and its record passes the dynamics' independent check
(registry.ROUTES[dynamics].check). best is taken over every verified run, the default
included; gap = best - default; pass = gap <= GAP_KG.

  python bench/generality.py [--only NAME] [--seeds 8] [--wide] [--processes 1] [--quick]
  python bench/generality.py --bounds        # build every problem, print its chi box, exit

--quick is a smoke test of the script only (population 5, 1 generation, 1 candidate, seeds
1-2); its gaps mean nothing. Prints one JSON line per run as it finishes. Last line: one JSON
object {problem: {default_m_f_kg, default_s, runs, best_m_f_kg, best_seed, best_run, gap_kg,
pass}}.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time

from orbit_opt import catalogue, registry, strategies

GAP_KG = 0.05
QUICK = ["search.population=5", "search.generations=1", "search.candidates=1"]
QUICK_SEEDS = 2

_VENUS_NODES = json.dumps([{"type": "departure", "body": "earth", "vinf_km_s": 0.2},
                           {"type": "rendezvous", "body": "venus", "vinf_km_s": 0.0}])


def _named(name: str, description: str) -> list[str]:
    # the definition's name must equal the problem's (problem.definition_problem)
    return [f"name={name}", f"definition.name={name}", f"description={description}"]


# name: (catalogue case, overrides). Halo phase bounds are left derived, so they follow the
# overridden halos (one period each).
PROBLEMS = {
    "l1-l2-south": ("paper001-l1halo-l2halo", _named(
        "l1-l2-south", "L1 north -> L2 south halo, A_z 8000 km, otherwise Table 9") + [
        "definition.arrival.branch=south"]),
    "l2-l1": ("paper001-l1halo-l2halo", _named(
        "l2-l1", "L2 -> L1 halo (A_z 8000 km): Table 9 reversed") + [
        "definition.departure.libration_point=L2", "definition.arrival.libration_point=L1"]),
    # both halos build at 12000 km (the L2 family ends near 29 000 km)
    "l1-l2-12000": ("paper001-l1halo-l2halo", _named(
        "l1-l2-12000", "L1 -> L2 halo, both A_z 12000 km, otherwise Table 9") + [
        "definition.departure.az_km=12000", "definition.arrival.az_km=12000"]),
    # the 2026 opportunity: on an energy-row scan the best t0 is 9725-9750 (energy m_f 1291 kg
    # at TOF 500 d, 2026-09), so the box starts 75 d before it; TOF bounds as the base case's
    "earth-mars-2026": ("paper001-earth-mars", _named(
        "earth-mars-2026", "Earth -> Mars, late-2026 window, otherwise paper 001 4.1") + [
        "definition.t0_bounds_mjd2000=9650,9950", "definition.notes=generality test bed"]),
    # one leg to another planet (the paper's Venus case has 4 free points): the energy row
    # converged at all 42 points of a 7 x 6 scan of t0 9400-9700, TOF 200-450 d, best ~1288 kg
    # at t0 9650, TOF 250 d, so the DE's cheap model works here; the box holds that optimum
    # and the near-1-revolution ones around t0 9500-9600, TOF 350-450 d (a --quick run's
    # fuel optimum: 1292.79 kg at t0 9500.6, TOF on its 450 d bound)
    "earth-venus-2026": ("paper001-earth-mars", _named(
        "earth-venus-2026", "Earth -> Venus rendezvous, one leg, 2026, paper 001 4.1's "
                            "spacecraft") + [
        f"definition.nodes={_VENUS_NODES}", "definition.t0_bounds_mjd2000=9450,9750",
        "definition.tof_bounds_days=[[200.0, 450.0]]", "definition.notes=generality test bed"]),
}


def build(name: str, extra: tuple = ()):
    """PROBLEMS[name] with the run's overrides on top (validated by the loader)."""
    base, overrides = PROBLEMS[name]
    return catalogue.builtin(base).with_overrides(list(overrides) + list(extra))


def run_specs(names, seeds: int, wide: bool, quick: bool) -> list:
    """(problem, run label, seed, overrides) for every run, each problem's default first."""
    common = QUICK if quick else []
    specs = []
    for name in names:
        p = build(name, common)
        s = p.search
        specs.append((name, "default", s.seed, common))
        specs += [(name, "seed", k, common + [f"search.seed={k}"]) for k in range(2, seeds + 1)]
        if wide:
            specs.append((name, "wide", s.seed, common + [f"search.population={2 * s.population}"]))
    return specs


def run_one(spec) -> dict:
    """One solve_local run, timed, its record checked independently."""
    name, label, seed, overrides = spec
    p = build(name, overrides)
    marks = []      # the last DE generation's time splits the DE stage from the routes
    t0 = time.perf_counter()
    try:
        out = strategies.solve_local(p, on_generation=lambda k, gen: marks.append(
            time.perf_counter()))
    except Exception as exc:   # noqa: BLE001 - one failed run must not end the bench
        return dict(problem=name, run=label, seed=seed, status="error", verified=False,
                    m_f_kg=None, wall_s=round(time.perf_counter() - t0, 1), de_s=None,
                    chi=None, check=[], note=f"{type(exc).__name__}: {exc}"[:300])
    wall_s = time.perf_counter() - t0
    rec = out.record
    why = registry.ROUTES[p.dynamics].check(rec) if rec is not None else ["no record"]
    return dict(problem=name, run=label, seed=seed, status=out.status,
                verified=out.status == "converged" and not why,
                m_f_kg=None if rec is None else float(rec["m_f_kg"]),
                wall_s=round(wall_s, 1), de_s=round(marks[-1] - t0, 1) if marks else None,
                chi=None if out.chi is None else [float(x) for x in out.chi],
                check=why, note=out.note[:300])


def summary(rows: list) -> dict:
    """Per problem: the default, every run, the best verified run and the gap."""
    out = {}
    for name in dict.fromkeys(r["problem"] for r in rows):
        mine = [r for r in rows if r["problem"] == name]
        d = next(r for r in mine if r["run"] == "default")
        ok = [r for r in mine if r["verified"]]
        best = max(ok, key=lambda r: r["m_f_kg"]) if ok else None
        d_mf = d["m_f_kg"] if d["verified"] else None
        gap = best["m_f_kg"] - d_mf if best and d_mf is not None else None
        out[name] = dict(default_m_f_kg=d_mf, default_s=d["wall_s"],
                         runs=[{k: r[k] for k in ("run", "seed", "status", "verified", "m_f_kg",
                                                  "wall_s", "de_s")} for r in mine],
                         best_m_f_kg=best and best["m_f_kg"], best_seed=best and best["seed"],
                         best_run=best and best["run"], gap_kg=gap,
                         **{"pass": gap is not None and gap <= GAP_KG})
    return out


def print_bounds(names):
    for name in names:
        p = build(name)
        rt = registry.ROUTES[p.dynamics]
        lo, hi = rt.bounds(p)
        print(json.dumps({"problem": name, "dynamics": p.dynamics, "chi": {
            n: [float(a), float(b)] for n, a, b in zip(rt.chi_names(p), lo, hi)}}), flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=list(PROBLEMS), action="append", default=[],
                    help="a problem to run (repeatable); default: all")
    ap.add_argument("--seeds", type=int, default=8, help="multistart seeds 2..N")
    ap.add_argument("--wide", action="store_true", help="also the default seed, population x2")
    ap.add_argument("--processes", type=int, default=1, help="runs in parallel (fork pool)")
    ap.add_argument("--quick", action="store_true", help="smoke test: tiny search, seeds 1-2")
    ap.add_argument("--bounds", action="store_true", help="print each chi box and exit")
    args = ap.parse_args()
    names = args.only or list(PROBLEMS)
    if args.bounds:
        print_bounds(names)
        return 0
    specs = run_specs(names, QUICK_SEEDS if args.quick else args.seeds, args.wide, args.quick)
    rows = []
    if args.processes > 1:
        with multiprocessing.get_context("fork").Pool(args.processes) as pool:
            for row in pool.imap_unordered(run_one, specs):
                rows.append(row)
                print(json.dumps(row), flush=True)
    else:
        for spec in specs:
            rows.append(run_one(spec))
            print(json.dumps(rows[-1]), flush=True)
    print(json.dumps(summary(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
