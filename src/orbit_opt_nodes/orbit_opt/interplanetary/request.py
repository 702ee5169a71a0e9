"""Paper 001's two-body interplanetary problems (dynamics "two_body_cartesian") as the
pipeline carries them: the definition (interplanetary.problem's dict), the method and the
search settings of method=multistep, validated with errors naming the field."""
from __future__ import annotations

from dataclasses import field
from typing import Annotated, Literal

from pydantic import Field
from pydantic.dataclasses import dataclass

from orbit_opt.interplanetary import multileg
from orbit_opt.interplanetary.problem import InterplanetaryProblem
from orbit_opt.problem import (DefinitionProblem, SearchSettings, apply_overrides, check_guesses,
                               definition_problem)
from orbit_opt.schema import SECTION, FieldError, Int, Positive

# ---- paper 001: two-body interplanetary problems in the pipeline ----------------------------
TWO_BODY = "two_body_cartesian"


@dataclass(config=SECTION)
class TwoBodySearchSettings(SearchSettings):
    """SearchSettings for paper 001's two-body problems, plus the budget of each candidate's
    NLP over chi (multileg.optimise): SLSQP iterations and wall time [s]. When either runs
    out the job ends with the best exact bang-bang point so far and says why. The wall time
    is checked before each new NLP point (one point, with its gradient, can take up to about
    a minute on GTOC3), so 400 s keeps a job inside the DE manager's 600 s
    candidate_refine_timeout_s.
    """
    nlp_iterations: Annotated[Int, Field(ge=0, le=10000)] = 30
    """SLSQP iterations of a candidate's NLP."""
    nlp_max_wall_s: Positive = 400.0
    """Wall-time budget of a candidate's NLP [s]."""


@dataclass(config=SECTION)
class TwoBodyProblem(DefinitionProblem):
    """Paper 001's interplanetary problem as the pipeline carries it: the definition (an
    orbit_opt.interplanetary.InterplanetaryProblem as a dict: nodes with bodies, spacecraft,
    chi bounds in MJD2000 and days, masses in kg) plus how to solve it.
    """
    search: TwoBodySearchSettings = field(default_factory=TwoBodySearchSettings)
    """The DE over chi and each candidate's NLP budget."""
    dynamics: Literal["two_body_cartesian"] = TWO_BODY
    """Heliocentric two-body dynamics, bodies from DE421 or the problem's own."""

    @property
    def interplanetary(self):
        """The definition as an InterplanetaryProblem (built and validated on each access)."""
        return InterplanetaryProblem.from_dict(self.definition)

    def with_overrides(self, overrides: list[str]) -> "TwoBodyProblem":
        """Apply "section.key=value" strings (e.g. search.seed=3, definition.tof_bounds_days=...);
        overrides and ProblemError as in problem.apply_overrides.

        Returns
        -------
        TwoBodyProblem
            A new problem, validated by two_body_from_dict (ProblemError if invalid).
        """
        return two_body_from_dict(apply_overrides(self.to_dict(), overrides))


def _searchable(definition: dict) -> InterplanetaryProblem:
    """The definition built, with a non-empty search box (an epoch fixed by the user would be
    lo == hi, which the DE cannot search)."""
    ip = InterplanetaryProblem.from_dict(definition)
    boxes = [(("t0_bounds_mjd2000",), ip.t0_bounds_mjd2000)] + [
        (("tof_bounds_days", k), b) for k, b in enumerate(ip.tof_bounds_days)]
    for path, (lo, hi) in boxes:
        if not lo < hi:
            where = path[0] + "".join(f"[{k}]" for k in path[1:])
            raise FieldError(f"{where}: empty interval [{lo}, {hi}]; the search needs "
                             "lower < upper", path)
    return ip


def two_body_from_dict(data: dict) -> TwoBodyProblem:
    """A validated TwoBodyProblem from its plain-data dict (problem.definition_problem).

    Raises
    ------
    FieldError
        For the first invalid field, named by its path.
    """
    p = definition_problem(TwoBodyProblem, data, _searchable)
    ip = p.interplanetary
    lo, hi = zip(*multileg.chi_bounds(ip))
    check_guesses(p.search, multileg.chi_names(ip), lo, hi)
    return p
