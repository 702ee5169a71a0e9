"""The CR3BP walk from p = 1 to bang-bang, old control against new, on DE candidates.

For each candidate (chi + energy costates): the fuel start at p = 1, then
`LegSolver.to_bang_bang` twice from it:
- "old": the control used until 2026-12-15 (bang-bang only from the walk's end, back to the
  target after a refinement, hybr after every failed damped Newton, no jump guard);
- "new": CR3BPRouteOptions' defaults.
Per candidate: wall time, Newton solves, the p bang-bang was solved from, and its m_f.

    python research/cr3bp_walk.py                    # the stored L1 -> L2 candidate (~25 s)
    python research/cr3bp_walk.py --de paper001-l1halo-l2halo:1-7 paper001-circular-l1halo:1-2 \
        paper001-gto-l1halo:1                        # candidates of the DE stage, in-process
    python research/cr3bp_walk.py --rows-only --de paper001-circular-l1halo:1-8
                                                     # converged / flyable DE rows per seed
    python research/cr3bp_walk.py --tof-walk --de paper001-circular-l1halo:3,4,6,7
                                                     # the fuel start along TOF per candidate

--de runs the pipeline's DE stage in this process (strategies.base.LocalPipeline, the same
rows and costs; jobs skipped) for each case:seeds and takes its candidates. The last line is
one JSON object.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from orbit_opt import catalogue
from orbit_opt.cr3bp import tof_walk
from orbit_opt.cr3bp.leg import CR3BPRouteOptions
from orbit_opt.cr3bp import work as cr3bp_work

ROOT = Path(__file__).resolve().parents[1]

OLD = replace(CR3BPRouteOptions(), bang_bang_from=math.inf, regrow=None, hybr_below=math.inf,
              max_jump=math.inf)
NEW = CR3BPRouteOptions()


def de_candidates(name, seed, stats=None, extra=()):
    """The jobs' payloads of the first DE stage (one process; no restarts, as the jobs are
    skipped and would count as failed); stats gets the rows' counts."""
    from orbit_opt.strategies.base import LocalPipeline
    from orbit_opt.strategies.multistep import MultiStepStrategy
    problem = catalogue.builtin(name).with_overrides([f"search.seed={seed}", *extra,
                                                      "search.restarts=0"])
    pipe = LocalPipeline(problem)
    got, outs = {}, []
    real = pipe.evaluate

    def evaluate(kind, rows, generation=0):
        outs.append(real(kind, rows, generation))
        return outs[-1]

    def jobs(kind, payloads, accept=None):
        got["payloads"] = [np.asarray(p, float) for p in payloads]
        return [None] * len(payloads)
    pipe.evaluate, pipe.jobs = evaluate, jobs
    MultiStepStrategy(problem).run(pipe)
    if stats is not None:
        o = np.vstack(outs)
        w = cr3bp_work.WARM
        stats.update(rows=len(o), converged=int(np.sum(o[:, 1] > 0.5)),
                     flyable=int(np.sum((o[:, 1] > 0.5) & (o[:, 3 + w] > 0.5))))
    return problem, got.get("payloads", [])


def case_seeds(specs):
    """[(case, seed)] of "case:a-b" / "case:a,b,c" specs."""
    out = []
    for spec in specs:
        name, seeds = spec.split(":")
        lo, _, hi = seeds.partition("-")
        out += [(name, s) for s in
                (range(int(lo), int(hi) + 1) if hi else map(int, seeds.split(",")))]
    return out


def walk(problem, payload, opts):
    tp, leg = cr3bp_work.SOLVERS.get(problem)
    n = cr3bp_work.n_chi(problem)
    x0, xf, tof = tp.boundary(payload[:n])
    z1 = leg.fuel_from_energy(x0, xf, tof, payload[n:], CR3BPRouteOptions())
    if z1 is None:
        return None
    calls = {"n": 0}
    real = leg.newton

    def counted(*a, **k):
        calls["n"] += 1
        return real(*a, **k)
    leg.newton = counted
    try:
        t = time.perf_counter()
        bb, _, p = leg.to_bang_bang(x0, xf, tof, z1, 1.0, opts)
        wall = time.perf_counter() - t
    finally:
        del leg.newton
    return dict(wall_s=round(wall, 3), newton=calls["n"], p=p,
                m_f_kg=bb.m_f * tp.spacecraft.m0_kg if bb.converged else None)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--de", nargs="*", default=None, metavar="CASE:SEEDS",
                    help="e.g. paper001-l1halo-l2halo:1-7 (seeds a-b or a,b,c)")
    ap.add_argument("--rows-only", action="store_true",
                    help="with --de: only count each first DE stage's converged and flyable "
                         "rows (no restarts, no walks)")
    ap.add_argument("--tof-walk", action="store_true",
                    help="with --de: the fuel start at each first-stage candidate, along TOF "
                         "when it fails there (cr3bp/tof_walk.fly)")
    a = ap.parse_args()
    if a.tof_walk:
        out = []
        for name, s in case_seeds(a.de or []):
            problem, pls = de_candidates(name, s)
            tp, leg = cr3bp_work.SOLVERS.get(problem)
            n = cr3bp_work.n_chi(problem)
            for k, pl in enumerate(pls):
                t = time.perf_counter()
                f = tof_walk.fly(tp, leg, pl[:n], pl[n:], CR3BPRouteOptions())
                out.append(dict(case=name, seed=s, candidate=k, flew=f.z is not None,
                                walked=f.walked, tof_tu=[round(c, 4) for c, _, _ in f.tries],
                                wall_s=round(time.perf_counter() - t, 1)))
                print(out[-1], flush=True)
        print(json.dumps(dict(tof_walk=out, flew=sum(o["flew"] for o in out),
                              flew_at_own_tof=sum(o["flew"] and not o["walked"] for o in out),
                              candidates=len(out))))
        return
    if a.rows_only:
        counts = []
        for name, s in case_seeds(a.de or []):
            st = {}
            de_candidates(name, s, st)
            counts.append(dict(case=name, seed=s, **st))
            print(counts[-1], flush=True)
        print(json.dumps(dict(de_rows=counts)))
        return
    cands = []
    if a.de is None:
        d = json.loads((ROOT / "tests" / "data" / "cr3bp_l1l2_jump_candidate.json").read_text())
        cands.append(("stored candidate", catalogue.builtin(d["problem"]),
                      np.r_[d["chi"], d["z_energy"]]))
    else:
        for name, s in case_seeds(a.de):
            problem, pls = de_candidates(name, s)
            cands += [(f"{name} seed {s} candidate {k}", problem, pl)
                      for k, pl in enumerate(pls)]
    rows, same, dm, t_old, t_new = [], 0, 0.0, 0.0, 0.0
    for label, problem, pl in cands:
        old, new = walk(problem, pl, OLD), walk(problem, pl, NEW)
        rows.append(dict(candidate=label, old=old, new=new))
        print(label, "old", old, "new", new, flush=True)
        if old is None:
            continue
        t_old += old["wall_s"]
        t_new += new["wall_s"]
        if (old["m_f_kg"] is None) == (new["m_f_kg"] is None):
            if old["m_f_kg"] is None or abs(old["m_f_kg"] - new["m_f_kg"]) < 1e-6:
                same += 1
            if old["m_f_kg"] is not None:
                dm = max(dm, abs(old["m_f_kg"] - new["m_f_kg"]))
    started = sum(r["old"] is not None for r in rows)
    print(json.dumps(dict(candidates=len(rows), fuel_started=started, same_outcome=same,
                          max_abs_dm_f_kg=dm, old_wall_s=round(t_old, 2),
                          new_wall_s=round(t_new, 2), rows=rows)))


if __name__ == "__main__":
    main()
