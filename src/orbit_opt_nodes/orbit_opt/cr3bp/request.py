"""Paper 001's Earth-Moon CR3BP problems (dynamics "cr3bp") as the pipeline carries them:
the definition (cr3bp.definition's dict), the method and the search settings of
method=multistep, validated with errors naming the field."""
from __future__ import annotations

from dataclasses import field
from typing import Annotated, Literal

from pydantic import Field
from pydantic.dataclasses import dataclass

from orbit_opt.cr3bp.definition import from_definition, optional_definition_keys
from orbit_opt.problem import (DefinitionProblem, SearchSettings, apply_overrides, check_guesses,
                               definition_problem)
from orbit_opt.schema import SECTION, Finite, Int

# ---- paper 001: Earth-Moon CR3BP transfers (section 5.5) in the pipeline ---------------------
CR3BP = "cr3bp"


@dataclass(config=SECTION)
class CR3BPSearchSettings(SearchSettings):
    """SearchSettings for CR3BP problems, plus the route's budget: ACT starts per energy row
    (Table 10's box), tangential ACT starts (k T_max along the velocity; multi-revolution
    geocentric departures), the bang-bang NLP's trust box (scaled chi), re-centrings and
    tracked-step halvings, and the global stage's restarts.
    """
    population: Annotated[Int, Field(ge=5, le=2000)] = 16
    """DE population size."""
    generations: Annotated[Int, Field(ge=0, le=100000)] = 4
    """DE generations after the initial population."""
    energy_starts: Annotated[Int, Field(ge=0, le=100)] = 4
    """ACT starts per energy row."""
    tangential_starts: Annotated[list[Annotated[Finite, Field(gt=0, le=1)]], Field(
        max_length=20, json_schema_extra={"default": []})] = field(default_factory=list)
    """Extra energy starts, each k in (0, 1]: thrust k T_max along the velocity."""
    nlp_radius: Annotated[Finite, Field(gt=0, le=1)] = 0.005
    """Half-width of the bang-bang NLP's first trust box, in scaled chi."""
    nlp_radius_factor: Annotated[Finite, Field(ge=1, le=100)] = 4.0
    """How far the trust box adapts: it doubles after a round that ended on its edge, up to
    nlp_radius times this, and halves after a round that stalled without gain, down to
    nlp_radius over this, before the NLP ends (1: a fixed box)."""
    nlp_rounds: Annotated[Int, Field(ge=0, le=10000)] = 200
    """Most re-centred rounds of the bang-bang NLP (the stall rule usually ends it first)."""
    nlp_iterations: Annotated[Int, Field(ge=1, le=1000)] = 15
    """SLSQP iterations per round."""
    nlp_halvings: Annotated[Int, Field(ge=0, le=30)] = 6
    """Tracked-step halvings before a point counts as failed."""
    nlp_stall_kg: Annotated[Finite, Field(ge=0, le=1000)] = 1e-4
    """The NLP's stall rule: a round stops once nlp_stall_evaluations new points in a row
    (failed ones too) have not raised its best m_f by this much [kg]; a round that gained
    less than this ends the NLP (after the box has shrunk, nlp_radius_factor)."""
    nlp_stall_evaluations: Annotated[Int, Field(ge=0, le=1000)] = 4
    """New points in a row of the stall rule (0: no stall rule)."""
    restarts: Annotated[Int, Field(ge=0, le=100)] = 2
    """DE restarts (new seed, solved rows kept as warm starts) while no candidate's route
    converged; they cost nothing when the first DE's candidates fly. Default 2: a user's
    L1 -> L2 (south) halo and the GTO with omega in chi each had a seed whose first DE found
    no flyable candidate (bench/generality.py, docs/results/paper001.md)."""


@dataclass(config=SECTION)
class CR3BPProblem(DefinitionProblem):
    """A CR3BP transfer as the pipeline carries it: the definition (cr3bp.definition
    from_definition's dict: spacecraft kg / N / s, halos by libration point and A_z km,
    TOF bounds in days, phases in TU, angles in rad) plus how to solve it.
    """
    search: CR3BPSearchSettings = field(default_factory=CR3BPSearchSettings)
    """The DE over chi and the route's budget."""
    dynamics: Literal["cr3bp"] = CR3BP
    """The Earth-Moon circular restricted three-body problem, synodic frame."""

    @property
    def transfer(self):
        """The cr3bp.problem / cr3bp.gto dataclass (HaloToHaloProblem, CircularToHaloProblem or
        GtoToHaloProblem), built from the definition on each access.
        """
        return from_definition(self.definition)

    def with_overrides(self, overrides: list[str]) -> "CR3BPProblem":
        """Apply "section.key=value" strings (e.g. search.seed=3, definition.tof_days=10,30); a
        definition key left out while off (optional_definition_keys, e.g. the kick) can be set
        too. overrides and ProblemError as in problem.apply_overrides.

        Returns
        -------
        CR3BPProblem
            A new problem, validated by cr3bp_from_dict (ProblemError if invalid).
        """
        d = self.to_dict()
        # options a definition leaves out while they are off (e.g. the circular kick) can
        # still be set by an override
        named = {o.split("=", 1)[0].strip() for o in overrides}
        for k, v in optional_definition_keys(d["definition"]).items():
            if f"definition.{k}" in named:
                d["definition"].setdefault(k, v)
        return cr3bp_from_dict(apply_overrides(d, overrides))


def cr3bp_from_dict(data: dict) -> CR3BPProblem:
    """A validated CR3BPProblem from its plain-data dict (problem.definition_problem).

    Raises
    ------
    FieldError
        For the first invalid field, named by its path.
    """
    p = definition_problem(CR3BPProblem, data, from_definition)
    tp = p.transfer
    check_guesses(p.search, list(tp.chi_names), tp.lower(), tp.upper())
    return p
