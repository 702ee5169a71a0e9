"""Paper 000's transfer problem (dynamics "mee"): orbits, spacecraft, the chi box of
section 5 (PARAMETER_NAMES), the cost variant of eq. (31) and the settings of each method.

Plain data on disk and on the wire, validated on load: every error names the offending field.
"""
from __future__ import annotations

import copy
import json
from dataclasses import asdict, field
from typing import Annotated, ClassVar, Literal

from pydantic import AfterValidator, Field
from pydantic.dataclasses import dataclass

from orbit_opt.constants import MU_EARTH_KM3_S2
from orbit_opt.equinoctial.units import DU_KM, CanonicalUnits
from orbit_opt.errors import ProblemError
from orbit_opt.problem import apply_overrides
from orbit_opt.schema import (
    SECTION,
    Bool,
    Box,
    FieldError,
    Finite,
    Int,
    Name,
    NonNegative,
    Positive,
    validate,
)

MEE = "mee"            # the dynamics name of these problems

PARAMETER_NAMES = ["lambda1_0", "lambda2_0", "lambda3_0", "lambda4_0", "lambda5_0",
                   "lambda7_0", "x6_0_rad", "tf_s"]

COST_VARIANTS = ("eq31", "eq31_lambda7_x100", "plain_hf")

STRATEGIES = ("best1exp",)

METHODS = ("auto", "ihm", "continuation")

MAX_POPULATION = 2000

MAX_GENERATIONS = 1_000_000

@dataclass(config=SECTION)
class Orbit:
    """A Keplerian orbit of paper 000's problems (initial or final), classical elements."""
    a_km: Positive
    """Semi-major axis [km]."""
    e: Annotated[NonNegative, Field(lt=1)]
    """Eccentricity: closed orbits only."""
    i_deg: Annotated[Finite, Field(ge=0, lt=180)]
    """Inclination [deg]; MEE are prograde, so below 180."""
    raan_deg: Finite
    """Right ascension of the ascending node [deg]."""
    argp_deg: Finite = 0.0
    """Argument of perigee [deg]."""
    true_anomaly_deg: Finite = 0.0
    """True anomaly [deg]; kept with the problem, not used by the evaluation (the departure
    longitude is chi's x6_0_rad, the final one is free unless constrained_final[5])."""
    true_anomaly_free: Bool = True
    """Whether the true anomaly is free (kept with the problem, as true_anomaly_deg)."""


@dataclass(config=SECTION)
class Spacecraft:
    """Paper 000's spacecraft (section 5.1): thrust, mass and the exhaust velocity itself."""
    max_thrust_n: Positive
    """Maximum thrust T_max [N]."""
    initial_mass_kg: Positive
    """Initial mass m0 [kg]."""
    exhaust_velocity_m_s: Positive
    """Effective exhaust velocity c [m/s] (paper 000: 3922.6 m/s)."""


Tolerance = Annotated[Finite, Field(ge=1e-16, le=1e-4)]
# a chi box [lower, upper] kept as a list, the form the wire and the stored records have
ChiBox = Annotated[Box, AfterValidator(list)]


@dataclass(config=SECTION)
class DESettings:
    """method=ihm's DE (paper 000 section 4.2, Table 1) and its evaluation tolerance."""
    population: Annotated[Int, Field(ge=5, le=MAX_POPULATION)] = 100
    """DE population size (paper 000 Table 1: 100)."""
    f: Annotated[Finite, Field(gt=0, le=2)] = 0.8
    """Mutation factor F."""
    cr: Annotated[Finite, Field(ge=0, le=1)] = 0.7
    """Crossover probability CR."""
    strategy: Literal["best1exp"] = "best1exp"
    """DE variant: DE/best/1/exp."""
    max_generations: Annotated[Int, Field(ge=1, le=MAX_GENERATIONS)] = 3000
    """Generations per restart."""
    j_mod_tolerance: NonNegative = 1e-3
    """Stop a restart when the best J_mod is below it."""
    stagnation_window: Annotated[Int, Field(ge=1)] = 300
    """Stop a restart after this many generations without improvement."""
    seed: Annotated[Int, Field(ge=0, le=2**31 - 1)] = 1
    """Seed of restart 0; restart k uses seed + k."""
    integration_tolerance: Tolerance = 1e-10
    """heyoka tolerance of the DE's J_mod rows."""
    self_adaptive: Bool = False
    """jDE self-adaptive F and CR (search.de)."""
    restarts: Annotated[Int, Field(ge=1, le=1000)] = 1
    """DE runs."""


@dataclass(config=SECTION)
class RefinementSettings:
    """method=ihm's polish of DE candidates (refine.Refiner) and what counts as an extremal."""
    enabled: Bool = True
    """Polish at all."""
    nelder_mead_max_iterations: Annotated[Int, Field(ge=0, le=1_000_000)] = 1500
    """Nelder-Mead iterations of the first stage (0: shooting only)."""
    candidates: Annotated[Int, Field(ge=1, le=1000)] = 34
    """Distinct DE individuals polished per restart, spread over the population's rank
    order."""
    shooting_tolerance: Positive = 1e-10
    """Residual norm at which the shooting stages stop."""
    integration_tolerance: Tolerance = 1e-13
    """heyoka tolerance of the refinement and of the final evaluation."""
    accept_j_mod: Positive = 1e-6
    """Unit-costate J_mod at or below which a refined point is an extremal (archive entry);
    the finite-difference shooting floors near 1e-8 on paper 000's transfer (Jacobian
    condition ~1e9), DE points sit at 1e-3 and above."""
    max_candidate_j_mod: Positive = 0.5
    """DE individuals above this J_mod are not polished: polishing effort follows what the
    population offers (the all-coast plateau sits at 0.827; DE points near extremals at
    1e-3..1e-1), and at most one candidate per 10 DE generations is polished."""
    stop_at_first_extremal: Bool = False
    """Stop polishing at the first verified extremal in candidate order (deterministic: the
    same for any evaluator count), instead of polishing every candidate for the best one."""


@dataclass(config=SECTION)
class ContinuationSettings:
    """method=continuation (orbit_opt.strategies.continuation)."""
    starts: Annotated[Int, Field(ge=1, le=100)] = 2
    """Families traced, from the shortest min-time transfers."""
    multistart_samples: Annotated[Int, Field(ge=1, le=100000)] = 400
    """Random min-time starts scored by their residual."""
    multistart_solves: Annotated[Int, Field(ge=1, le=10000)] = 20
    """Best-scored starts solved by Levenberg-Marquardt (at most multistart_samples)."""
    seed: Annotated[Int, Field(ge=0, le=2**31 - 1)] = 1
    """Seed of the multistart."""
    max_family_points: Annotated[Int, Field(ge=2, le=100000)] = 1000
    """Most points traced per min-fuel family."""


@dataclass(config=SECTION)
class Problem:
    """Paper 000's minimum-fuel transfer problem (dynamics "mee").

    chi = PARAMETER_NAMES: [lambda1_0 .. lambda5_0, lambda7_0 (canonical costates), x6_0_rad
    (departure longitude [rad]), tf_s (time of flight [s])].
    """
    dynamics: ClassVar[str] = MEE
    name: Name
    """Letters, digits and - _ . only."""
    initial_orbit: Orbit
    """The departure orbit."""
    final_orbit: Orbit
    """The target orbit."""
    spacecraft: Spacecraft
    """T_max [N], m0 [kg], c [m/s]."""
    bounds: dict[str, ChiBox]
    """chi name -> [lower, upper] for every name of PARAMETER_NAMES (the DE box, eq. 26):
    lambda1_0..lambda5_0 and lambda7_0 canonical, x6_0_rad [rad], tf_s [s] (lower > 0)."""
    description: str = ""
    """Free text."""
    constrained_final: Annotated[list[Bool], Field(
        min_length=6, max_length=6, json_schema_extra={"default": [True] * 5 + [False]})] = \
        field(default_factory=lambda: [True] * 5 + [False])
    """Which final MEE x1..x6 are targeted (psi, eq. 29); the others are free, with
    lambda_i(t_f) = 0 (default: x1..x5 targeted, x6 free)."""
    mu_km3_s2: Positive = MU_EARTH_KM3_S2
    """Gravitational parameter [km^3/s^2]."""
    du_km: Positive = DU_KM
    """Distance unit [km] (paper 000: 6378.136 km)."""
    cost_variant: Literal[COST_VARIANTS] = "eq31"
    """The J_mod variant of eq. (31)."""
    unit_costate: Bool = True
    """Evaluate J_mod on the costate scaled to unit norm: closes eq. (31)'s costate-scale
    loophole (docs/model-facts.md#costate-scale-loophole); psi and H_f/std are scale-free,
    only lambda6_f changes."""
    de: DESettings = field(default_factory=DESettings)
    """The DE of method=ihm."""
    refinement: RefinementSettings = field(default_factory=RefinementSettings)
    """The polish of method=ihm."""
    method: Literal[METHODS] = "auto"
    """How the manager solves it (a strategy, orbit_opt.strategies): "ihm" = paper 000's DE +
    refinement, "continuation" = min-time multistart -> min-fuel family -> free-time solve,
    "auto" = continuation, then the DE route if that finds no verified extremal."""
    continuation: ContinuationSettings = field(default_factory=ContinuationSettings)
    """The settings of method=continuation."""

    # ---- derived quantities --------------------------------------------------------------
    @property
    def units(self) -> CanonicalUnits:
        """The canonical units of this problem (DU = du_km, mu = 1 DU^3/TU^2)."""
        return CanonicalUnits(self.mu_km3_s2, self.du_km)

    @property
    def u_max(self) -> float:
        """T_max/m0 in DU/TU^2."""
        sc = self.spacecraft
        return self.units.accel_m_s2_to_canonical(sc.max_thrust_n / sc.initial_mass_kg)

    @property
    def c(self) -> float:
        """Effective exhaust velocity in DU/TU."""
        return self.units.speed_m_s_to_canonical(self.spacecraft.exhaust_velocity_m_s)

    @property
    def lower(self) -> list:
        """Lower bounds of chi in PARAMETER_NAMES order (canonical costates, rad, s)."""
        return [float(self.bounds[n][0]) for n in PARAMETER_NAMES]

    @property
    def upper(self) -> list:
        """Upper bounds of chi in PARAMETER_NAMES order (canonical costates, rad, s)."""
        return [float(self.bounds[n][1]) for n in PARAMETER_NAMES]

    def to_dict(self) -> dict:
        """The problem as plain data (problem_from_dict's input): a dict of every field, nested
        dataclasses as dicts."""
        return asdict(self)

    def to_json(self) -> str:
        """The problem as JSON with sorted keys (problem_from_json's input; the cache key of
        kinds.ProblemCache).

        Returns
        -------
        str
            json.dumps(to_dict(), sort_keys=True).
        """
        return json.dumps(self.to_dict(), sort_keys=True)

    def copy(self) -> "Problem":
        """A deep copy of the problem.

        Returns
        -------
        Problem
            An independent copy.
        """
        return copy.deepcopy(self)

    def with_unit_costate(self) -> "Problem":
        """This problem judged on the unit-norm costate (refinement and shooting always are:
        a true extremal, whatever the DE used).

        Returns
        -------
        Problem
            self if unit_costate is already set, else a copy with it set.
        """
        if self.unit_costate:
            return self
        q = self.copy()
        q.unit_costate = True
        return q

    def with_overrides(self, overrides: list[str]) -> "Problem":
        """Apply "section.key=value" strings (e.g. de.seed=7, bounds.tf_s=20000,40000).

        Parameters
        ----------
        overrides : list of str
            Items for problem.apply_overrides (ProblemError there for an unknown key or an
            unparsable value).

        Returns
        -------
        Problem
            A new validated problem (problem_from_dict; ProblemError if invalid).
        """
        return problem_from_dict(apply_overrides(self.to_dict(), overrides))

    def evaluation_budget(self) -> tuple[int, int]:
        """(population, population x generations x restarts): the manager's limits.

        Returns
        -------
        population : int
            Rows per DE generation.
        total : int
            Rows of the whole DE: population (max_generations + 1) restarts.
        """
        d = self.de
        return d.population, d.population * (d.max_generations + 1) * d.restarts

def problem_from_dict(data: dict) -> Problem:
    """A validated Problem from its plain-data dict (its schema, then check()).

    Parameters
    ----------
    data : dict
        The problem's fields (Problem.to_dict's form); the nested sections are built as their
        dataclasses, absent ones take their defaults.

    Returns
    -------
    Problem
        The validated problem.

    Raises
    ------
    ProblemError
        On any unknown, missing or invalid field; the message names it.
    """
    p = validate(Problem, data)
    check(p)
    return p

def problem_from_json(text: str) -> Problem:
    """A validated Problem from JSON text (problem_from_dict of the parsed text).

    Parameters
    ----------
    text : str
        The problem as JSON.

    Returns
    -------
    Problem
        The validated problem.

    Raises
    ------
    ProblemError
        On invalid JSON or any invalid field.
    """
    try:
        return problem_from_dict(json.loads(text))
    except json.JSONDecodeError as exc:
        raise ProblemError(f"problem: invalid JSON ({exc})")

def check(p: Problem) -> None:
    """The checks that span fields, which the schema's types cannot state: the bounds name
    every chi parameter, a positive time of flight, and no more solves than samples.

    Raises
    ------
    FieldError
        For the first invalid field, named by its path.
    """
    unknown = sorted(set(p.bounds) - set(PARAMETER_NAMES))
    if unknown:
        raise FieldError(f"bounds.{unknown[0]}: unknown parameter; expected "
                         f"{', '.join(PARAMETER_NAMES)}", ("bounds", unknown[0]))
    missing = [n for n in PARAMETER_NAMES if n not in p.bounds]
    if missing:
        raise FieldError(f"bounds: missing parameter(s) {', '.join(missing)}", ("bounds",))
    if p.bounds["tf_s"][0] <= 0:
        raise FieldError("bounds.tf_s: time of flight must be positive", ("bounds", "tf_s"))
    c = p.continuation
    if c.multistart_solves > c.multistart_samples:
        raise FieldError("continuation.multistart_solves: must not exceed multistart_samples",
                         ("continuation", "multistart_solves"))
