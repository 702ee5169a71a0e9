"""Wall time of a full campaign (DE restarts + refinement) on one problem, all cores.

  python research/solve.py [problem] [--set key=value ...] [--processes N] [--save]

Prints progress, the archive of distinct extremals, and (last line) one JSON object.
--save writes converged solutions to src/orbit_opt_nodes/orbit_opt/solutions/.
"""
from __future__ import annotations

import argparse
import json
import os
import time

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue
from orbit_opt.equinoctial.campaign import Campaign
import _pool   # research/_pool.py


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("problem", nargs="?", default="paper000-global")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--processes", type=int, default=os.cpu_count())
    ap.add_argument("--candidates", type=int, default=None)
    ap.add_argument("--save", action="store_true")
    args = ap.parse_args()
    p = catalogue.builtin(args.problem).with_overrides(args.set)
    pool = _pool.Pool(p, args.processes)
    t0 = time.time()

    def on_gen(restart, gen):
        if gen.index % 100 == 0 or gen.stop_reason:
            print(f"restart {restart} gen {gen.index:5d} best {gen.best_cost:.3e} median "
                  f"{gen.median_cost:.3e} evals {gen.evaluations} {time.time() - t0:7.1f} s",
                  flush=True)

    camp = Campaign(p, batch=pool.batch, refine_many=pool.refine_many,
                    candidates_per_run=args.candidates, on_generation=on_gen,
                    log=lambda m: print(m, flush=True))
    res = camp.run()
    pool.close()
    names = camp.final_ev.residual_names
    print(f"refined candidates ({len(res.refined)}):")
    for restart, chi, e in sorted(res.refined, key=lambda r: r[2].j_mod):
        print(f"  restart {restart}: J_mod {e.j_mod:.3e} x7f {e.x7f:.5f} t_f {e.tf_s:.1f} s "
              f"arcs {e.powered_arcs} status {int(e.status)}")
    if args.save:
        for k, entry in enumerate(res.archive.entries):
            path = equinoctial_store.save(equinoctial_store.solution_record(
                p.name, entry.chi, entry.evaluation, names, camp.final_ev.tol,
                extra={"source": f"research/solve.py {' '.join(args.set)}"}), k)
            print("saved", path)
    e = res.evaluation
    print(json.dumps({"problem": p.name, "status": res.status, "wall_time_s": res.wall_time_s,
                      "evaluations": res.evaluations, "generations": res.generations,
                      "x7f": e.x7f, "tf_s": e.tf_s, "J_mod": e.j_mod, "powered_arcs": e.powered_arcs,
                      "archive": [{"x7f": en.evaluation.x7f, "tf_s": en.evaluation.tf_s,
                                   "J_mod": en.evaluation.j_mod,
                                   "powered_arcs": en.evaluation.powered_arcs,
                                   "chi": [float(v) for v in en.chi]}
                                  for en in res.archive.entries],
                      "processes": args.processes}))


if __name__ == "__main__":
    main()
