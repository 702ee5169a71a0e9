"""A process pool whose workers each hold a compiled evaluator and refiner for one problem
(research/solve.py)."""
from __future__ import annotations

import multiprocessing as mp

import numpy as np

_EV = None
_REF = None


def _init(problem_json, tol):
    global _EV, _REF
    from orbit_opt.equinoctial.cost import TransferEvaluator
    from orbit_opt.equinoctial.problem import problem_from_json
    from orbit_opt.equinoctial.refine import Refiner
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
        from orbit_opt.equinoctial.refine import RefineResult
        return [RefineResult(c, None) for c in self.pool.map(_refine, chis, chunksize=1)]

    def close(self):
        self.pool.close()
        self.pool.join()
