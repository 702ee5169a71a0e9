"""The transfer problem definition: one plain-data type for the whole pipeline.

Problems are dicts/JSON/YAML on disk and on the wire, validated on load: every error names
the offending field.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

from orbit_opt.cr3bp.definition import from_definition, optional_definition_keys
from orbit_opt.errors import ProblemError
from orbit_opt.problem import (
    SearchSettings,
    apply_overrides,
    check_search,
    envelope_from_dict,
    number,
)

# ---- paper 001: Earth-Moon CR3BP transfers (section 5.5) in the pipeline ---------------------
CR3BP = "cr3bp"

CR3BP_METHODS = ("auto", "multistep")

@dataclass
class CR3BPSearchSettings(SearchSettings):
    """SearchSettings for CR3BP problems, plus the route's budget: ACT starts per energy row
    (Table 10's box), tangential ACT starts (k T_max along the velocity; multi-revolution
    geocentric departures), the bang-bang NLP's trust box (scaled chi), re-centrings and
    tracked-step halvings, and the global stage's restarts."""
    population: int = 16
    generations: int = 4
    energy_starts: int = 4
    tangential_starts: list = field(default_factory=list)
    nlp_radius: float = 0.005
    nlp_rounds: int = 60
    nlp_iterations: int = 15
    nlp_halvings: int = 6          # tracked-step halvings before a point counts as failed
    # DE restarts (new seed, solved rows kept as warm starts) while no candidate's route
    # converged
    restarts: int = 0

@dataclass
class CR3BPProblem:
    """A CR3BP transfer as the pipeline carries it: the definition (cr3bp.problems
    from_definition's dict: spacecraft kg / N / s, halos by libration point and A_z km,
    TOF bounds in days, phases in TU, angles in rad) plus how to solve it."""
    name: str
    definition: dict
    description: str = ""
    method: str = "auto"
    search: CR3BPSearchSettings = field(default_factory=CR3BPSearchSettings)
    dynamics: str = CR3BP

    @property
    def transfer(self):
        """The cr3bp.problems dataclass (HaloToHaloProblem or CircularToHaloProblem)."""
        return from_definition(self.definition)

    def to_dict(self) -> dict:
        return asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    def with_overrides(self, overrides: list[str]) -> "CR3BPProblem":
        d = self.to_dict()
        # options a definition leaves out while they are off (e.g. the circular kick) can
        # still be set by an override
        named = {o.split("=", 1)[0].strip() for o in overrides}
        for k, v in optional_definition_keys(d["definition"]).items():
            if f"definition.{k}" in named:
                d["definition"].setdefault(k, v)
        return cr3bp_from_dict(apply_overrides(d, overrides))

    def evaluation_budget(self) -> tuple[int, int]:
        s = self.search
        return s.population, s.population * (s.generations + 1)

def cr3bp_from_dict(data: dict) -> CR3BPProblem:
    return envelope_from_dict(CR3BPProblem, CR3BPSearchSettings, data, validate_cr3bp)


def validate_cr3bp(p: CR3BPProblem) -> None:
    if p.dynamics != CR3BP:
        raise ProblemError(f"dynamics: expected {CR3BP!r}, got {p.dynamics!r}")
    if not isinstance(p.name, str) or not p.name.strip() or \
            not all(ch.isalnum() or ch in "-_." for ch in p.name):
        raise ProblemError(f"name: a non-empty string of letters, digits and - _ ., got {p.name!r}")
    if p.method not in CR3BP_METHODS:
        raise ProblemError(f"method: {p.method!r} is not a method for {CR3BP} problems; "
                           f"expected one of {', '.join(CR3BP_METHODS)}")
    if not isinstance(p.definition, dict):
        raise ProblemError("definition: expected a mapping (a CR3BP transfer)")
    try:
        tp = p.transfer
    except (TypeError, ValueError) as exc:   # cr3bp.problems names the field
        raise ProblemError(f"definition.{exc}") from None
    if tp.name != p.name:
        raise ProblemError(f"definition.name: {tp.name!r} differs from name {p.name!r}")
    s = p.search
    check_search(s, (("energy_starts", 0, 100), ("nlp_rounds", 0, 10000),
                     ("nlp_iterations", 1, 1000), ("nlp_halvings", 0, 30), ("restarts", 0, 100)))
    if not 0.0 < number(s.nlp_radius, "search.nlp_radius") <= 1.0:
        raise ProblemError(f"search.nlp_radius: must be in (0, 1], got {s.nlp_radius}")
    if not isinstance(s.tangential_starts, list) or len(s.tangential_starts) > 20:
        raise ProblemError("search.tangential_starts: expected a list of at most 20 numbers")
    for k, v in enumerate(s.tangential_starts):
        if not 0.0 < number(v, f"search.tangential_starts[{k}]") <= 1.0:
            raise ProblemError(f"search.tangential_starts[{k}]: must be in (0, 1] (x T_max)")
