"""Paper 001's two-body interplanetary problems (dynamics "two_body_cartesian") as the
pipeline carries them: the definition (interplanetary.problem's dict), the method and the
search settings of method=multistep, validated with errors naming the field."""
from __future__ import annotations

from dataclasses import dataclass, field

from orbit_opt.errors import ProblemError
from orbit_opt.interplanetary.problem import InterplanetaryProblem
from orbit_opt.problem import (
    DefinitionProblem,
    SearchSettings,
    apply_overrides,
    check_envelope,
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
    candidate_refine_timeout_s.

    Parameters
    ----------
    population, generations, f, cr, seed, candidates
        As in SearchSettings.
    nlp_iterations : int, optional
        SLSQP iterations of a candidate's NLP (0-10000).
    nlp_max_wall_s : float, optional
        Wall-time budget of a candidate's NLP [s] (> 0).
    """
    nlp_iterations: int = 30
    nlp_max_wall_s: float = 400.0

@dataclass
class TwoBodyProblem(DefinitionProblem):
    """Paper 001's interplanetary problem as the pipeline carries it: the definition (an
    orbit_opt.interplanetary.InterplanetaryProblem as a dict: nodes with bodies, spacecraft,
    chi bounds in MJD2000 and days, masses in kg) plus how to solve it.

    Parameters
    ----------
    name : str
        The problem's name; must equal definition["name"].
    definition : dict
        InterplanetaryProblem.to_dict()'s form.
    description, method : str, optional
        As in problem.DefinitionProblem (both methods: the multistep route).
    search : TwoBodySearchSettings, optional
        The DE over chi and each candidate's NLP budget.
    dynamics : str, optional
        Always "two_body_cartesian".
    """
    search: TwoBodySearchSettings = field(default_factory=TwoBodySearchSettings)
    dynamics: str = TWO_BODY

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


def two_body_from_dict(data: dict) -> TwoBodyProblem:
    """A TwoBodyProblem from its plain-data dict, checked by validate_two_body.

    Parameters, Returns and Raises as in problem.envelope_from_dict.
    """
    return envelope_from_dict(TwoBodyProblem, TwoBodySearchSettings, data, validate_two_body)


def validate_two_body(p: TwoBodyProblem) -> None:
    """Raise ProblemError naming the field on any invalid entry of a TwoBodyProblem.

    Checks the dynamics and method, that the definition builds an InterplanetaryProblem of the
    same name, that every chi box (t0, each TOF) has lower < upper, and the search settings.

    Parameters
    ----------
    p : TwoBodyProblem
        The problem to check.

    Raises
    ------
    ProblemError
        For the first invalid field.
    """
    check_envelope(p, TWO_BODY, TWO_BODY_METHODS, "an interplanetary problem")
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
