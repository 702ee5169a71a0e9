"""Paper 001's Earth-Moon CR3BP problems (dynamics "cr3bp") as the pipeline carries them:
the definition (cr3bp.definition's dict), the method and the search settings of
method=multistep, validated with errors naming the field."""
from __future__ import annotations

from dataclasses import dataclass, field

from orbit_opt.cr3bp.definition import from_definition, optional_definition_keys
from orbit_opt.errors import ProblemError
from orbit_opt.problem import (
    DefinitionProblem,
    SearchSettings,
    apply_overrides,
    check_envelope,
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
    tracked-step halvings, and the global stage's restarts.

    Parameters
    ----------
    population, generations, f, cr, seed, candidates
        As in SearchSettings (defaults here: 16 rows, 4 generations).
    energy_starts : int, optional
        ACT starts per energy row (0-100).
    tangential_starts : list of float, optional
        Extra energy starts, each k in (0, 1]: thrust k T_max along the velocity (at most 20).
    nlp_radius : float, optional
        Half-width of the bang-bang NLP's trust box, scaled chi, in (0, 1].
    nlp_rounds : int, optional
        Re-centred rounds of the bang-bang NLP (0-10000).
    nlp_iterations : int, optional
        SLSQP iterations per round (1-1000).
    nlp_halvings : int, optional
        Tracked-step halvings before a point counts as failed (0-30).
    restarts : int, optional
        DE restarts while no candidate's route converged (0-100).
    """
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
class CR3BPProblem(DefinitionProblem):
    """A CR3BP transfer as the pipeline carries it: the definition (cr3bp.definition
    from_definition's dict: spacecraft kg / N / s, halos by libration point and A_z km,
    TOF bounds in days, phases in TU, angles in rad) plus how to solve it.

    Parameters
    ----------
    name : str
        Letters, digits and - _ . only; must equal definition["name"].
    definition : dict
        cr3bp.definition's form (its "type": halo_to_halo, circular_to_halo, gto_to_halo).
    description, method : str, optional
        As in problem.DefinitionProblem (both methods: the multistep route).
    search : CR3BPSearchSettings, optional
        The DE over chi and the route's budget.
    dynamics : str, optional
        Always "cr3bp".
    """
    search: CR3BPSearchSettings = field(default_factory=CR3BPSearchSettings)
    dynamics: str = CR3BP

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
    """A CR3BPProblem from its plain-data dict, checked by validate_cr3bp.

    Parameters, Returns and Raises as in problem.envelope_from_dict.
    """
    return envelope_from_dict(CR3BPProblem, CR3BPSearchSettings, data, validate_cr3bp)


def validate_cr3bp(p: CR3BPProblem) -> None:
    """Raise ProblemError naming the field on any invalid entry of a CR3BPProblem.

    Checks the dynamics, name and method, that the definition builds a transfer of the same
    name (its errors under "definition."), and the search settings.

    Parameters
    ----------
    p : CR3BPProblem
        The problem to check.

    Raises
    ------
    ProblemError
        For the first invalid field.
    """
    check_envelope(p, CR3BP, CR3BP_METHODS, "a CR3BP transfer")
    if not isinstance(p.name, str) or not p.name.strip() or \
            not all(ch.isalnum() or ch in "-_." for ch in p.name):
        raise ProblemError(f"name: a non-empty string of letters, digits and - _ ., got {p.name!r}")
    try:
        tp = p.transfer
    except (TypeError, ValueError) as exc:   # cr3bp.definition names the field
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
