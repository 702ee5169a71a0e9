"""Per-problem caches of compiled core objects, and the Refine request handling shared by the
refiner node and the evaluators' refine service."""
from __future__ import annotations

from collections import OrderedDict
from typing import Callable

import numpy as np

from orbit_opt.problems import PARAMETER_NAMES, ProblemError
from orbit_opt.refine import Refiner, RefineResult

from . import common, convert


class ProblemCache:
    """factory(problem) per problem message, least recently used out (building compiles)."""

    def __init__(self, factory: Callable, size: int):
        self.factory = factory
        self.size = size
        self._items: OrderedDict = OrderedDict()

    def get(self, problem_msg):
        """The cached object for a validated problem; raises ProblemError naming the field."""
        p = convert.problem_from_msg(problem_msg)
        key = common.problem_key(p.to_json())
        obj = self._items.get(key)
        if obj is None:
            obj = self._items[key] = self.factory(p)
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        self._items.move_to_end(key)
        return obj


class RefinerCache(ProblemCache):
    def __init__(self, size: int):
        super().__init__(Refiner, size)

    def refine(self, req) -> tuple[Refiner, RefineResult]:
        """Validate the request and refine; raises ProblemError naming the bad field."""
        chi = np.asarray(req.parameters, float)
        if chi.shape != (len(PARAMETER_NAMES),) or not np.all(np.isfinite(chi)):
            raise ProblemError(f"parameters: expected {len(PARAMETER_NAMES)} finite values")
        ref = self.get(req.problem)
        return ref, ref.refine(chi)
