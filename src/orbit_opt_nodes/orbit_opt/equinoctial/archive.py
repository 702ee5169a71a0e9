"""Archive of distinct converged solutions (paper 000 section 5.3: transfers 3 and 4)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from orbit_opt.equinoctial.cost import Evaluation
from orbit_opt.propagation.status import Status


@dataclass
class Entry:
    chi: np.ndarray
    evaluation: Evaluation
    source: str = ""

    @property
    def converged(self) -> bool:
        return self.evaluation.status == Status.OK


@dataclass
class Archive:
    """Keeps converged extremals (J_mod <= tolerance) that differ in x7f or arc structure.

    t_f alone does not distinguish solutions: a coast at either end can be stretched without
    changing the transfer (free-time degeneracy, docs/model-facts.md#free-time-degeneracy),
    so x7f and the arc count do.
    """
    tolerance: float = 1e-8
    x7f_resolution: float = 1e-5
    entries: list = field(default_factory=list)

    def add(self, chi, e: Evaluation, source: str = "") -> bool:
        if e.status != Status.OK or not e.j_mod <= self.tolerance:
            return False
        for k, old in enumerate(self.entries):
            same = (abs(old.evaluation.x7f - e.x7f) <= self.x7f_resolution
                    and old.evaluation.powered_arcs == e.powered_arcs)
            if same:
                if e.j_mod < old.evaluation.j_mod:
                    self.entries[k] = Entry(np.array(chi, float), e, source)
                return False
        self.entries.append(Entry(np.array(chi, float), e, source))
        self.entries.sort(key=lambda en: -en.evaluation.x7f)
        return True

    def best(self) -> Entry | None:
        return self.entries[0] if self.entries else None
