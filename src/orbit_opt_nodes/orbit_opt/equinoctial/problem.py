"""Paper 000's transfer problem (dynamics "mee"): orbits, spacecraft, the chi box of
section 5 (PARAMETER_NAMES), the cost variant of eq. (31) and the settings of each method.

Plain data on disk and on the wire, validated on load: every error names the offending field.
"""
from __future__ import annotations

import copy
import json
from dataclasses import asdict, dataclass, field
from typing import ClassVar

from orbit_opt.constants import MU_EARTH_KM3_S2
from orbit_opt.equinoctial.units import DU_KM, CanonicalUnits
from orbit_opt.errors import ProblemError
from orbit_opt.problem import apply_overrides, build, check_ints, number

MEE = "mee"            # the dynamics name of these problems

PARAMETER_NAMES = ["lambda1_0", "lambda2_0", "lambda3_0", "lambda4_0", "lambda5_0",
                   "lambda7_0", "x6_0_rad", "tf_s"]

COST_VARIANTS = ("eq31", "eq31_lambda7_x100", "plain_hf")

STRATEGIES = ("best1exp",)

METHODS = ("auto", "ihm", "continuation")

MAX_POPULATION = 2000

MAX_GENERATIONS = 1_000_000

@dataclass
class Orbit:
    """A Keplerian orbit of paper 000's problems (initial or final), classical elements.

    Parameters
    ----------
    a_km : float
        Semi-major axis [km], > 0.
    e : float
        Eccentricity, 0 <= e < 1.
    i_deg : float
        Inclination [deg], in [0, 180) (MEE are prograde).
    raan_deg : float
        Right ascension of the ascending node [deg].
    argp_deg : float, optional
        Argument of perigee [deg].
    true_anomaly_deg : float, optional
        True anomaly [deg]; kept with the problem, not used by the evaluation (the departure
        longitude is chi's x6_0_rad, the final one is free unless constrained_final[5]).
    true_anomaly_free : bool, optional
        Whether the true anomaly is free (kept with the problem, as true_anomaly_deg).
    """
    a_km: float
    e: float
    i_deg: float
    raan_deg: float
    argp_deg: float = 0.0
    true_anomaly_deg: float = 0.0
    true_anomaly_free: bool = True

@dataclass
class Spacecraft:
    """Paper 000's spacecraft (section 5.1): thrust, mass and the exhaust velocity itself.

    Parameters
    ----------
    max_thrust_n : float
        Maximum thrust T_max [N].
    initial_mass_kg : float
        Initial mass m0 [kg].
    exhaust_velocity_m_s : float
        Effective exhaust velocity c [m/s] (paper 000: 3922.6 m/s).
    """
    max_thrust_n: float
    initial_mass_kg: float
    exhaust_velocity_m_s: float

@dataclass
class DESettings:
    """method=ihm's DE (paper 000 section 4.2, Table 1) and its evaluation tolerance.

    Parameters
    ----------
    population : int, optional
        DE population size, 5 to MAX_POPULATION (paper 000 Table 1: 100).
    f : float, optional
        Mutation factor F, in (0, 2].
    cr : float, optional
        Crossover probability CR, in [0, 1].
    strategy : str, optional
        DE variant; only "best1exp" (DE/best/1/exp).
    max_generations : int, optional
        Generations per restart, 1 to MAX_GENERATIONS.
    j_mod_tolerance : float, optional
        Stop a restart when the best J_mod is below it (>= 0).
    stagnation_window : int, optional
        Stop a restart after this many generations without improvement (>= 1).
    seed : int, optional
        Seed of restart 0; restart k uses seed + k (>= 0).
    integration_tolerance : float, optional
        heyoka tolerance of the DE's J_mod rows, in [1e-16, 1e-4].
    self_adaptive : bool, optional
        jDE self-adaptive F and CR (search.de).
    restarts : int, optional
        DE runs, 1-1000.
    """
    population: int = 100          # paper 000 Table 1
    f: float = 0.8
    cr: float = 0.7
    strategy: str = "best1exp"
    max_generations: int = 3000
    j_mod_tolerance: float = 1e-3
    stagnation_window: int = 300
    seed: int = 1
    integration_tolerance: float = 1e-10
    self_adaptive: bool = False
    restarts: int = 1

@dataclass
class RefinementSettings:
    """method=ihm's polish of DE candidates (refine.Refiner) and what counts as an extremal.

    Parameters
    ----------
    enabled : bool, optional
        Polish at all.
    nelder_mead_max_iterations : int, optional
        Nelder-Mead iterations of the first stage, 0 to 1e6 (0: shooting only).
    candidates : int, optional
        Distinct DE individuals polished per restart, 1-1000 (spread over the rank order).
    shooting_tolerance : float, optional
        Residual norm at which the shooting stages stop (> 0).
    integration_tolerance : float, optional
        heyoka tolerance of the refinement and of the final evaluation, in [1e-16, 1e-4].
    accept_j_mod : float, optional
        Unit-costate J_mod at or below which a refined point is an extremal (> 0).
    max_candidate_j_mod : float, optional
        DE individuals above this J_mod are not polished (> 0).
    stop_at_first_extremal : bool, optional
        Stop polishing at the first verified extremal in candidate order.
    """
    enabled: bool = True
    nelder_mead_max_iterations: int = 1500
    # distinct DE individuals polished per restart, spread over the population's rank order
    candidates: int = 34
    shooting_tolerance: float = 1e-10
    integration_tolerance: float = 1e-13
    # a refined point with unit-costate J_mod at or below this is an extremal (archive entry);
    # the finite-difference shooting floors near 1e-8 on paper 000's transfer (Jacobian
    # condition ~1e9), DE points sit at 1e-3 and above
    accept_j_mod: float = 1e-6
    # Polishing effort follows what the population offers: individuals above this J_mod are not
    # polished (the all-coast plateau sits at 0.827; DE points near extremals at 1e-3..1e-1),
    # and at most one candidate per 10 DE generations is polished
    max_candidate_j_mod: float = 0.5
    # stop polishing at the first verified extremal in candidate order (deterministic: the
    # same for any evaluator count), instead of polishing every candidate for the best one
    stop_at_first_extremal: bool = False

@dataclass
class ContinuationSettings:
    """method=continuation (orbit_opt.strategies.continuation).

    Parameters
    ----------
    starts : int, optional
        Families traced, from the shortest min-time transfers (1-100).
    multistart_samples : int, optional
        Random min-time starts scored by their residual (1-100000).
    multistart_solves : int, optional
        Best-scored starts solved by Levenberg-Marquardt (1-10000, <= multistart_samples).
    seed : int, optional
        Seed of the multistart (0 to 2^31 - 1).
    max_family_points : int, optional
        Most points traced per min-fuel family (2-100000).
    """
    starts: int = 2                 # families traced, from the shortest min-time transfers
    multistart_samples: int = 400
    multistart_solves: int = 20
    seed: int = 1
    max_family_points: int = 1000

@dataclass
class Problem:
    """Paper 000's minimum-fuel transfer problem (dynamics "mee"), validated by validate().

    chi = PARAMETER_NAMES: [lambda1_0 .. lambda5_0, lambda7_0 (canonical costates), x6_0_rad
    (departure longitude [rad]), tf_s (time of flight [s])].

    Parameters
    ----------
    name : str
        Letters, digits and - _ . only.
    initial_orbit, final_orbit : Orbit
        Departure and target orbits.
    spacecraft : Spacecraft
        T_max [N], m0 [kg], c [m/s].
    bounds : dict
        chi name -> [lower, upper] for every name of PARAMETER_NAMES (DE box, eq. 26); the
        costates canonical, x6_0_rad [rad], tf_s [s] (lower > 0).
    description : str, optional
        Free text.
    constrained_final : list of bool, optional
        Which final MEE x1..x6 are targeted (psi, eq. 29); the others are free, with
        lambda_i(t_f) = 0 (default: x1..x5 targeted, x6 free).
    mu_km3_s2 : float, optional
        Gravitational parameter [km^3/s^2] (default MU_EARTH_KM3_S2).
    du_km : float, optional
        Distance unit [km] (paper 000: 6378.136 km).
    cost_variant : str, optional
        The J_mod variant of eq. (31), one of COST_VARIANTS.
    unit_costate : bool, optional
        Evaluate J_mod on the costate scaled to unit norm.
    de : DESettings, optional
        The DE of method=ihm.
    refinement : RefinementSettings, optional
        The polish of method=ihm.
    method : str, optional
        "auto", "ihm" or "continuation" (METHODS).
    continuation : ContinuationSettings, optional
        The settings of method=continuation.
    """
    dynamics: ClassVar[str] = MEE
    name: str
    initial_orbit: Orbit
    final_orbit: Orbit
    spacecraft: Spacecraft
    bounds: dict                    # name -> [lower, upper], names = PARAMETER_NAMES
    description: str = ""
    constrained_final: list = field(default_factory=lambda: [True] * 5 + [False])
    mu_km3_s2: float = MU_EARTH_KM3_S2
    du_km: float = DU_KM
    cost_variant: str = "eq31"
    # Evaluate J_mod on the costate scaled to unit norm: closes eq. (31)'s costate-scale
    # loophole (docs/model-facts.md#costate-scale-loophole); psi and H_f/std are
    # scale-free, only lambda6_f changes.
    unit_costate: bool = True
    de: DESettings = field(default_factory=DESettings)
    refinement: RefinementSettings = field(default_factory=RefinementSettings)
    # how the manager solves it (a strategy, orbit_opt.strategies): "ihm" = paper 000's DE +
    # refinement, "continuation" = min-time multistart -> min-fuel family -> free-time solve,
    # "auto" = continuation, then the DE route if that finds no verified extremal
    method: str = "auto"
    continuation: ContinuationSettings = field(default_factory=ContinuationSettings)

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

_NESTED = {"initial_orbit": Orbit, "final_orbit": Orbit, "spacecraft": Spacecraft,
           "de": DESettings, "refinement": RefinementSettings,
           "continuation": ContinuationSettings}


def problem_from_dict(data: dict) -> Problem:
    """A validated Problem from its plain-data dict.

    Parameters
    ----------
    data : dict
        The problem's fields (Problem.to_dict's form); the nested sections are built as their
        dataclasses, absent ones take their defaults.

    Returns
    -------
    Problem
        The problem, checked by validate().

    Raises
    ------
    ProblemError
        On any unknown, missing or invalid field; the message names it.
    """
    p = build(Problem, data, "", nested=_NESTED)
    validate(p)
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

def _validate_orbit(o: Orbit, where: str, du_km: float) -> None:
    a = number(o.a_km, f"{where}.a_km", positive=True)
    e = number(o.e, f"{where}.e", nonneg=True)
    if e >= 1.0:
        raise ProblemError(f"{where}.e: closed orbits only (0 <= e < 1), got {e}")
    i = number(o.i_deg, f"{where}.i_deg")
    if not 0.0 <= i < 180.0:
        raise ProblemError(f"{where}.i_deg: must be in [0, 180) for MEE, got {i}")
    for name in ("raan_deg", "argp_deg", "true_anomaly_deg"):
        number(getattr(o, name), f"{where}.{name}")
    if a * (1.0 - e) <= 0.0:
        raise ProblemError(f"{where}: perigee radius must be positive")

def validate(p: Problem) -> None:
    """Raise ProblemError naming the field on any unphysical or malformed entry.

    Parameters
    ----------
    p : Problem
        The problem to check (name, mu and DU, both orbits, spacecraft, constrained_final, the
        bounds of every chi name, cost variant, method, and the de, refinement and
        continuation settings).

    Raises
    ------
    ProblemError
        For the first invalid field; the message names it.
    """
    if not isinstance(p.name, str) or not p.name.strip():
        raise ProblemError("name: must be a non-empty string")
    if not all(ch.isalnum() or ch in "-_." for ch in p.name):
        raise ProblemError(f"name: only letters, digits and - _ . allowed, got {p.name!r}")
    number(p.mu_km3_s2, "mu_km3_s2", positive=True)
    number(p.du_km, "du_km", positive=True)
    _validate_orbit(p.initial_orbit, "initial_orbit", p.du_km)
    _validate_orbit(p.final_orbit, "final_orbit", p.du_km)
    sc = p.spacecraft
    number(sc.max_thrust_n, "spacecraft.max_thrust_n", positive=True)
    number(sc.initial_mass_kg, "spacecraft.initial_mass_kg", positive=True)
    number(sc.exhaust_velocity_m_s, "spacecraft.exhaust_velocity_m_s", positive=True)
    cf = p.constrained_final
    if not (isinstance(cf, list) and len(cf) == 6 and all(isinstance(b, bool) for b in cf)):
        raise ProblemError("constrained_final: expected 6 booleans (x1..x6)")
    if not isinstance(p.bounds, dict):
        raise ProblemError("bounds: expected a mapping name -> [lower, upper]")
    unknown = sorted(set(p.bounds) - set(PARAMETER_NAMES))
    if unknown:
        raise ProblemError(f"bounds: unknown parameter(s) {', '.join(unknown)}; "
                           f"expected {', '.join(PARAMETER_NAMES)}")
    missing = [n for n in PARAMETER_NAMES if n not in p.bounds]
    if missing:
        raise ProblemError(f"bounds: missing parameter(s) {', '.join(missing)}")
    for n in PARAMETER_NAMES:
        b = p.bounds[n]
        if not (isinstance(b, (list, tuple)) and len(b) == 2):
            raise ProblemError(f"bounds.{n}: expected [lower, upper]")
        lo = number(b[0], f"bounds.{n}[0]")
        hi = number(b[1], f"bounds.{n}[1]")
        if not lo < hi:
            raise ProblemError(f"bounds.{n}: lower {lo} must be < upper {hi}")
    if p.bounds["tf_s"][0] <= 0:
        raise ProblemError("bounds.tf_s: time of flight must be positive")
    if p.cost_variant not in COST_VARIANTS:
        raise ProblemError(f"cost_variant: unknown {p.cost_variant!r}; "
                           f"expected one of {', '.join(COST_VARIANTS)}")
    if p.method not in METHODS:
        raise ProblemError(f"method: unknown {p.method!r}; expected one of {', '.join(METHODS)}")
    c = p.continuation
    check_ints(c, "continuation", (("starts", 1, 100), ("multistart_samples", 1, 100000),
                                    ("multistart_solves", 1, 10000), ("seed", 0, 2**31 - 1),
                                    ("max_family_points", 2, 100000)))
    if c.multistart_solves > c.multistart_samples:
        raise ProblemError("continuation.multistart_solves: must not exceed multistart_samples")
    de = p.de
    if de.strategy not in STRATEGIES:
        raise ProblemError(f"de.strategy: unknown {de.strategy!r}; expected one of {STRATEGIES}")
    if not (isinstance(de.population, int) and 5 <= de.population <= MAX_POPULATION):
        raise ProblemError(f"de.population: must be an integer in [5, {MAX_POPULATION}], "
                           f"got {de.population}")
    if not 0.0 < number(de.f, "de.f") <= 2.0:
        raise ProblemError(f"de.f: must be in (0, 2], got {de.f}")
    if not 0.0 <= number(de.cr, "de.cr") <= 1.0:
        raise ProblemError(f"de.cr: must be in [0, 1], got {de.cr}")
    if not (isinstance(de.max_generations, int) and 1 <= de.max_generations <= MAX_GENERATIONS):
        raise ProblemError(f"de.max_generations: must be in [1, {MAX_GENERATIONS}]")
    number(de.j_mod_tolerance, "de.j_mod_tolerance", nonneg=True)
    if not (isinstance(de.stagnation_window, int) and de.stagnation_window >= 1):
        raise ProblemError("de.stagnation_window: must be a positive integer")
    if not (isinstance(de.restarts, int) and 1 <= de.restarts <= 1000):
        raise ProblemError("de.restarts: must be an integer in [1, 1000]")
    if not isinstance(de.self_adaptive, bool):
        raise ProblemError("de.self_adaptive: must be a boolean")
    if not isinstance(de.seed, int) or isinstance(de.seed, bool) or de.seed < 0:
        raise ProblemError("de.seed: must be a non-negative integer")
    for where, tol in (("de.integration_tolerance", de.integration_tolerance),
                       ("refinement.integration_tolerance", p.refinement.integration_tolerance)):
        t = number(tol, where, positive=True)
        if not 1e-16 <= t <= 1e-4:
            raise ProblemError(f"{where}: must be in [1e-16, 1e-4], got {t}")
    number(p.refinement.shooting_tolerance, "refinement.shooting_tolerance", positive=True)
    number(p.refinement.accept_j_mod, "refinement.accept_j_mod", positive=True)
    number(p.refinement.max_candidate_j_mod, "refinement.max_candidate_j_mod", positive=True)
    if not isinstance(p.refinement.stop_at_first_extremal, bool):
        raise ProblemError("refinement.stop_at_first_extremal: must be a boolean")
    if not (isinstance(p.refinement.candidates, int) and 1 <= p.refinement.candidates <= 1000):
        raise ProblemError("refinement.candidates: must be an integer in [1, 1000]")
    if not (isinstance(p.refinement.nelder_mead_max_iterations, int)
            and 0 <= p.refinement.nelder_mead_max_iterations <= 1_000_000):
        raise ProblemError("refinement.nelder_mead_max_iterations: must be in [0, 1e6]")
