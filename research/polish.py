"""Polish one chi (Nelder-Mead + shooting) and optionally store it as a solution file.

  python research/polish.py PROBLEM '[chi...]' [--nm 0] [--save [--index K]]
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue
from orbit_opt.equinoctial.refine import Refiner


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("problem")
    ap.add_argument("chi", help="JSON list of the 8 parameters")
    ap.add_argument("--nm", type=int, default=0, help="Nelder-Mead iterations before shooting")
    ap.add_argument("--save", action="store_true")
    ap.add_argument("--index", type=int, default=0)
    ap.add_argument("--source", default="research/polish.py")
    args = ap.parse_args()
    p = catalogue.builtin(args.problem)
    R = Refiner(p)
    r = R.refine(np.array(json.loads(args.chi), float), nelder_mead_iterations=args.nm)
    e = r.evaluation
    print(f"J_mod {e.j_mod:.3e}  x7f {e.x7f:.6f}  t_f {e.tf_s:.2f} s  powered arcs {e.powered_arcs}")
    print("residuals", dict(zip(R.ev.residual_names, e.residuals)))
    rec = equinoctial_store.solution_record(p.name, r.chi, e, R.ev.residual_names, R.ev.tol,
                                    extra={"source": args.source})
    if args.save:
        print("saved", equinoctial_store.save(rec, args.index))
    print(json.dumps(rec))


if __name__ == "__main__":
    main()
