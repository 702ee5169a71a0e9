"""The transfer problem definition: one plain-data type for the whole pipeline.

Problems are dicts/JSON/YAML on disk and on the wire, validated on load: every error names
the offending field.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

from orbit_opt.errors import ProblemError
from orbit_opt.interplanetary.problem import InterplanetaryProblem
from orbit_opt.problem import (
    SearchSettings,
    apply_overrides,
    check_search,
    envelope_from_dict,
    number,
)

# ---- paper 001: two-body interplanetary problems in the pipeline ----------------------------
TWO_BODY = "two_body_cartesian"

TWO_BODY_METHODS = ("auto", "multistep")

@dataclass
class TwoBodySearchSettings(SearchSettings):
    """SearchSettings for paper 001's two-body problems, plus the budget of each candidate's
    NLP over chi (multileg.optimise): SLSQP iterations and wall time [s]. When either runs
    out the job ends with the best exact bang-bang point so far and says why. The wall time
    is checked before each new NLP point (one point, with its gradient, can take up to about
    a minute on GTOC3), so 400 s keeps a job inside the DE manager's 600 s
    candidate_refine_timeout_s."""
    nlp_iterations: int = 30
    nlp_max_wall_s: float = 400.0

@dataclass
class TwoBodyProblem:
    """Paper 001's interplanetary problem as the pipeline carries it: the definition (an
    orbit_opt.interplanetary.InterplanetaryProblem as a dict: nodes with bodies, spacecraft,
    chi bounds in MJD2000 and days, masses in kg) plus how to solve it."""
    name: str
    definition: dict
    description: str = ""
    method: str = "auto"
    search: TwoBodySearchSettings = field(default_factory=TwoBodySearchSettings)
    dynamics: str = TWO_BODY

    @property
    def interplanetary(self):
        return InterplanetaryProblem.from_dict(self.definition)

    def to_dict(self) -> dict:
        return asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    def with_overrides(self, overrides: list[str]) -> "TwoBodyProblem":
        return two_body_from_dict(apply_overrides(self.to_dict(), overrides))

    def evaluation_budget(self) -> tuple[int, int]:
        s = self.search
        return s.population, s.population * (s.generations + 1)

def two_body_from_dict(data: dict) -> TwoBodyProblem:
    return envelope_from_dict(TwoBodyProblem, TwoBodySearchSettings, data, validate_two_body)


def validate_two_body(p: TwoBodyProblem) -> None:
    if p.dynamics != TWO_BODY:
        raise ProblemError(f"dynamics: expected {TWO_BODY!r}, got {p.dynamics!r}")
    if p.method not in TWO_BODY_METHODS:
        raise ProblemError(f"method: {p.method!r} is not a method for {TWO_BODY} problems; "
                           f"expected one of {', '.join(TWO_BODY_METHODS)}")
    if not isinstance(p.definition, dict):
        raise ProblemError("definition: expected a mapping (an interplanetary problem)")
    try:
        ip = p.interplanetary
    except (TypeError, ValueError) as exc:    # ProblemError is a ValueError
        raise ProblemError(f"definition: {exc}") from None
    if ip.name != p.name:
        raise ProblemError(f"definition.name: {ip.name!r} differs from name {p.name!r}")
    # the search needs a non-empty box (an epoch fixed by the user would be lo == hi)
    boxes = [("t0_bounds_mjd2000", ip.t0_bounds_mjd2000)] + [
        (f"tof_bounds_days[{k}]", b) for k, b in enumerate(ip.tof_bounds_days)]
    for where, (lo, hi) in boxes:
        if not lo < hi:
            raise ProblemError(f"definition.{where}: empty interval [{lo}, {hi}]; the search "
                               "needs lower < upper")
    s = p.search
    check_search(s, (("nlp_iterations", 0, 10000),))
    number(s.nlp_max_wall_s, "search.nlp_max_wall_s", positive=True)
