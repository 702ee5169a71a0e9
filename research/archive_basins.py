"""Where a default-sized DE's rows lie, against its final population: the whole archive of a
multistep run's global stage (routes skipped), ranked by the rows' cheap model, to see
whether a basin the final population left is among the rows evaluated.

  python research/archive_basins.py [--problem earth-venus-2026] [--far-t0 9570]

The problem is one of bench/generality.py's. Printed: the archive's best rows (chi[:2] and
the row's energy-optimal m_f), the final population's t0 range, and the best rows with
t0 below --far-t0 (another basin). Last line: JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "bench"))
import generality  # noqa: E402  (bench/generality.py: the problems)

from orbit_opt.strategies import multistep  # noqa: E402
from orbit_opt.strategies.base import LocalPipeline  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default="earth-venus-2026")
    ap.add_argument("--far-t0", type=float, default=9570.0)
    a = ap.parse_args()
    pb = generality.build(a.problem)
    rows, outs, final = [], [], {}
    pipe = LocalPipeline(pb)
    real = pipe.evaluate

    def evaluate(kind, r, generation=0):
        out = real(kind, r, generation)
        rows.extend(np.asarray(r)[:, :2].tolist())
        outs.extend(np.asarray(out)[:, :2].tolist())
        return out
    pipe.evaluate = evaluate
    pipe.generation = lambda k, gen: final.update(pop=gen.population.copy())
    pipe.jobs = lambda kind, payloads, accept=None: [None] * len(payloads)    # the DE only
    multistep.MultiStepStrategy(pb).run(pipe)
    R, out = np.array(rows), np.array(outs)
    ok = out[:, 1] > 0.5
    order = [i for i in np.argsort(-np.where(ok, out[:, 0], -np.inf)) if ok[i]]
    top = [(R[i].round(2).tolist(), round(float(out[i, 0]), 3)) for i in order[:10]]
    far = [(R[i].round(2).tolist(), round(float(out[i, 0]), 3)) for i in order
           if R[i, 0] < a.far_t0][:5]
    print(json.dumps(dict(problem=a.problem, rows=len(R), top=top, far=far,
                          final_t0=[float(final["pop"][:, 0].min()),
                                    float(final["pop"][:, 0].max())])))


if __name__ == "__main__":
    main()
