"""A process pool whose workers each hold a compiled evaluator and refiner for one problem."""
from __future__ import annotations

import multiprocessing as mp
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src", "orbit_opt_nodes"))

_EV = None
_REF = None


def _init(problem_json, tol):
    global _EV, _REF
    from orbit_opt.cost import TransferEvaluator
    from orbit_opt.problems import problem_from_json
    from orbit_opt.refine import Refiner
    p = problem_from_json(problem_json)
    _EV = TransferEvaluator(p, tol=tol)
    _REF = Refiner(p)


def _batch(rows):
    return _EV.batch(rows)[0]


def _refine(chi):
    r = _REF.refine(chi)
    return r.chi


class Pool:
    def __init__(self, problem, processes: int, tol: float | None = None):
        self.n = processes
        self.pool = mp.get_context("fork").Pool(
            processes, initializer=_init,
            initargs=(problem.to_json(), tol or problem.de.integration_tolerance))

    def batch(self, rows):
        chunks = np.array_split(np.asarray(rows), self.n * 4)
        return np.concatenate(self.pool.map(_batch, [c for c in chunks if len(c)]))

    def refine_many(self, chis):
        from orbit_opt.refine import RefineResult
        return [RefineResult(c, None) for c in self.pool.map(_refine, chis, chunksize=1)]

    def close(self):
        self.pool.close()
        self.pool.join()
