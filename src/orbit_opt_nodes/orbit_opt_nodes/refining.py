"""The Refine request handling shared by the refiner node and the evaluators' refine service."""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from orbit_opt.problems import PARAMETER_NAMES, ProblemError
from orbit_opt.refine import Refiner, RefineResult

from . import common, convert


class RefinerCache:
    """Refiners (compiled at the refinement tolerance) per problem, least recently used out."""

    def __init__(self, size: int):
        self.size = size
        self._items: OrderedDict = OrderedDict()

    def refine(self, req) -> tuple[Refiner, RefineResult]:
        """Validate the request and refine; raises ProblemError naming the bad field."""
        p = convert.problem_from_msg(req.problem)
        chi = np.asarray(req.parameters, float)
        if chi.shape != (len(PARAMETER_NAMES),) or not np.all(np.isfinite(chi)):
            raise ProblemError(f"parameters: expected {len(PARAMETER_NAMES)} finite values")
        key = common.problem_key(p.to_json())
        ref = self._items.get(key)
        if ref is None:
            ref = self._items[key] = Refiner(p)
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        self._items.move_to_end(key)
        return ref, ref.refine(chi)
