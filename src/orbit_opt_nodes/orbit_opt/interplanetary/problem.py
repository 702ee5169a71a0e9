"""Problem data of paper 001 section 4 (two-body interplanetary transfers), validated: the
`definition` section of a "two_body_cartesian" problem (DEFINITION, its schema).

A problem is a chain of nodes (departure, rendezvous, ...) with the spacecraft and the bounds
of the parametric optimisation variables chi (departure epoch t0 [MJD2000, TDB], times of
flight [days], final mass [kg]). Bodies are DE421 planets, catalogued small bodies
(ephemeris package) or the problem's own (`bodies`: Keplerian elements or an SPK kernel,
registered with the ephemeris when the problem is built, so any process that builds it
knows them); frame ICRF, units km, km/s, kg, s, N.

Single legs (departure -> rendezvous) go through leg_problem() and leg_shooting / leg_route;
chains with the node types of Table 1 (free point, flyby, rendezvous with a stay, gravity
assist) go through multileg.chain_problem() and chain_shooting / chain_route. to_dict() /
from_dict() give a JSON-able round trip; every validation error names the offending field
by its path (FieldError.path), e.g. "nodes[1].body: ...".
"""
from __future__ import annotations

import copy
import math
import os
from dataclasses import replace
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, Field, Strict
from pydantic.dataclasses import dataclass

from orbit_opt.constants import DAY_S
from orbit_opt.ephemeris import (
    MU_SUN_KM3_S2,
    EpochOutOfRange,
    bodies,
    body_state,
    de421,
    small_bodies,
)
from orbit_opt.ephemeris.bodies import BodyDefinition, BodyName
from orbit_opt.errors import ProblemError  # noqa: F401  (re-exported: interplanetary.ProblemError)
from orbit_opt.interplanetary.leg_shooting import LegProblem
from orbit_opt.schema import (
    SECTION,
    FieldError,
    Finite,
    Interval,
    Name,
    NonNegative,
    Positive,
    checked,
    path_of,
    validate,
)
from orbit_opt.spacecraft import Spacecraft

NODE_TYPES = ("departure", "free_point", "flyby", "rendezvous", "gravity_assist", "arrival")
FINAL_NODE_TYPES = ("rendezvous", "arrival", "flyby")
INTERIOR_NODE_TYPES = ("free_point", "flyby", "rendezvous", "gravity_assist")
# Planetary GM [km^3/s^2] for gravity assists (DE421 header values, system GM for Mars/Venus)
BODY_MU_KM3_S2 = {"mercury": 22032.09, "venus": 324858.59, "earth": 398600.436,
                  "mars": 42828.376, "jupiter": 126712764.8, "saturn": 37940585.2}


def body_known(name: str) -> bool:
    """Whether `name` is a DE421 body, a catalogued small body or a registered one.

    Parameters
    ----------
    name : str
        A body name, case-insensitive (DE421: e.g. "mars"; small bodies as in
        small_bodies.json, e.g. "apophis", "1991 VG"; a problem's own `bodies` once a problem
        declaring them was built in this process).

    Returns
    -------
    bool
        False for a non-string too.
    """
    return bodies.known(name)


def _low_at_least_zero(b):
    if b[0] < 0:
        raise ValueError(f"lower {b[0]} must be >= 0")
    return b


def _low_positive(b):
    if not b[0] > 0:
        raise ValueError(f"lower {b[0]} must be > 0")
    return b


def _mass_bounds(b):
    lo, hi = b[0], math.inf if b[1] is None else b[1]
    if math.isnan(hi):
        raise ValueError("upper must be a number, or null for none")
    if not lo <= hi:
        raise ValueError(f"lower {lo} must not exceed upper {hi}")
    return (lo, hi)


# [lower, upper] with 0 <= lower <= upper / 0 < lower <= upper
NonNegativeInterval = Annotated[Interval, AfterValidator(_low_at_least_zero)]
PositiveInterval = Annotated[Interval, AfterValidator(_low_positive)]
# [lower, upper or null (none, inf)] kg
MassBounds = Annotated[tuple[NonNegative, Annotated[float, Strict(), Field(allow_inf_nan=True)]
                             | None], AfterValidator(_mass_bounds)]


def _fail(path: tuple, what: str):
    """Raise FieldError("<dotted path>: what", path)."""
    raise FieldError(f"{path_of(path)}: {what}", path)


@checked("node")
@dataclass(config=SECTION, frozen=True)
class Node:
    """One node of a chain (paper 001 Table 1); its body must be known to the problem (a
    DE421 body, a catalogued small body or one of the problem's `bodies`)."""
    type: Literal[NODE_TYPES]
    """One of "departure", "free_point", "flyby", "rendezvous", "gravity_assist",
    "arrival"."""
    body: Annotated[str, Strict()] | None = None
    """The body (case-insensitive name); null (or "") for a free point."""
    vinf_km_s: NonNegative | None = 0.0
    """|v_inf| [km/s] of a departure or a final flyby; null: free (a final flyby)."""
    vinf_direction: tuple[Finite, Finite, Finite] | None = None
    """Fixed v_inf direction (ICRF, non-zero, any length); null: free (transversality)."""
    stay_bounds_days: NonNegativeInterval | None = None
    """Interior rendezvous only: chi bounds of the stay [days], lower >= 0."""
    rp_bounds_km: PositiveInterval | None = None
    """Gravity assist (required there, only there): chi bounds of the pericentre radius r_p
    [km], lower = r_p,min > 0."""
    mu_body_km3_s2: Positive | None = None
    """Gravity assist: the body's GM [km^3/s^2]; default BODY_MU_KM3_S2's (required for a
    body without one there)."""

    def __post_init__(self):
        if self.type == "free_point":
            if self.body not in (None, ""):
                _fail(("body",), f"must be null for a free point, got {self.body!r}")
        elif not self.body:
            _fail(("body",), f"a {self.type} node needs a body")
        if self.vinf_direction is not None and not np.linalg.norm(self.vinf_direction) > 0:
            _fail(("vinf_direction",), "must be a non-zero vector")
        if self.stay_bounds_days is not None and self.type != "rendezvous":
            _fail(("stay_bounds_days",), f"only for a rendezvous, not a {self.type}")
        if self.type == "gravity_assist":
            if self.rp_bounds_km is None:
                _fail(("rp_bounds_km",), "required for a gravity_assist")
            if self.mu_body is None:
                _fail(("mu_body_km3_s2",), f"required for a gravity assist at {self.body!r} "
                      f"(BODY_MU_KM3_S2 has {sorted(BODY_MU_KM3_S2)})")
        elif self.rp_bounds_km is not None:
            _fail(("rp_bounds_km",), f"only for a gravity_assist, not a {self.type}")

    @property
    def mu_body(self) -> float | None:
        """The body's GM [km^3/s^2]: mu_body_km3_s2, else BODY_MU_KM3_S2's (None: unknown)."""
        if self.mu_body_km3_s2 is not None:
            return self.mu_body_km3_s2
        return BODY_MU_KM3_S2.get((self.body or "").lower())

    def to_dict(self) -> dict:
        """The node as plain data (from_dict's input; optional fields only when set).

        Returns
        -------
        dict
            type, body, vinf_km_s and the optional fields that are not None.
        """
        d = {"type": self.type, "body": self.body, "vinf_km_s": self.vinf_km_s}
        if self.vinf_direction is not None:
            d["vinf_direction"] = [float(x) for x in self.vinf_direction]
        if self.stay_bounds_days is not None:
            d["stay_bounds_days"] = [float(x) for x in self.stay_bounds_days]
        if self.rp_bounds_km is not None:
            d["rp_bounds_km"] = [float(x) for x in self.rp_bounds_km]
        if self.mu_body_km3_s2 is not None:
            d["mu_body_km3_s2"] = float(self.mu_body_km3_s2)
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "node") -> "Node":
        """A Node from plain data, errors under `where`.

        Parameters
        ----------
        d : dict
            Node fields (to_dict's form).
        where : str, optional
            The node's path in the problem for the message, e.g. "nodes[2]" (FieldError.path
            stays relative to the node).

        Returns
        -------
        Node
            The validated node.

        Raises
        ------
        FieldError
            For unknown or invalid fields, "<where>.<field>: ...".
        """
        try:
            return validate(cls, d)
        except FieldError as exc:
            raise FieldError(f"{where}.{exc}" if exc.path else f"{where}: {exc}",
                             exc.path) from None


def resolve_kernel_paths(d, base_dir: str):
    """The definition d with each body's relative SPK kernel path taken from base_dir (a
    copy; d itself when it declares no bodies)."""
    if not (isinstance(d, dict) and isinstance(d.get("bodies"), dict)):
        return d
    d = copy.deepcopy(d)
    for body in d["bodies"].values():
        spk = body.get("spk") if isinstance(body, dict) else None
        if isinstance(spk, dict) and isinstance(spk.get("path"), str) \
                and not os.path.isabs(os.path.expanduser(spk["path"])):
            spk["path"] = os.path.normpath(os.path.join(base_dir, spk["path"]))
    return d


@checked()
@dataclass(config=SECTION, frozen=True)
class InterplanetaryProblem:
    """A paper 001 two-body problem: the node chain, the spacecraft and the chi bounds.

    chi = (t0 [MJD2000], TOF of each leg [days], stay of each interior rendezvous [days], r_p of
    each gravity assist [km]) (multileg.chi_names). Bodies named by the nodes are DE421's,
    catalogued small bodies or the problem's own `bodies` (registered with the ephemeris
    when the problem is built).
    """
    name: Name
    """The problem's name (letters, digits and - _ .)."""
    nodes: Annotated[tuple[Node, ...], Field(min_length=2)]
    """The chain: first a departure, last a rendezvous, arrival or flyby, the interior ones
    free points, flybys, rendezvous (with a stay) or gravity assists."""
    spacecraft: Spacecraft
    """m0 [kg], T_max [N], Isp [s], g0 [m/s^2]."""
    t0_bounds_mjd2000: Interval
    """chi bounds of the departure epoch [MJD2000, TDB]."""
    tof_bounds_days: tuple[PositiveInterval, ...]
    """chi bounds of each leg's time of flight [days], one [lower > 0, upper] per leg."""
    m_f_bounds_kg: MassBounds = (0.0, math.inf)
    """Bounds of the final mass [kg]; an upper of null is none."""
    mu_sun_km3_s2: Positive = MU_SUN_KM3_S2
    """The Sun's GM of the dynamics [km^3/s^2] (default DE421's, 132712440040.9446)."""
    ephemeris: Literal["de421"] = "de421"
    """The planetary ephemeris: JPL DE421."""
    integration_tol: Positive = 1e-13
    """heyoka tolerance of the legs."""
    notes: str = ""
    """Free text (e.g. the paper's numbers)."""
    max_mission_days: Positive | None = None
    """Launch to last node [days] (sum of TOFs and stays), a linear constraint of the NLP;
    null: none."""
    bodies: dict[BodyName, BodyDefinition] | None = None
    """The problem's own bodies, name -> definition, used in nodes by name like the DE421
    bodies: osculating Keplerian elements or an SPK kernel. A name must not be a DE421
    body's; names are case-insensitive."""

    def __post_init__(self):
        nodes, n = self.nodes, len(self.nodes)
        if nodes[0].type != "departure":
            _fail(("nodes", 0, "type"), f"must be 'departure', got {nodes[0].type!r}")
        if nodes[-1].type not in FINAL_NODE_TYPES:
            _fail(("nodes", n - 1, "type"), f"must end the chain (one of "
                  f"{', '.join(FINAL_NODE_TYPES)}), got {nodes[-1].type!r}")
        for i, nd in enumerate(nodes[1:-1], 1):
            if nd.type not in INTERIOR_NODE_TYPES:
                _fail(("nodes", i, "type"), f"must be one of {', '.join(INTERIOR_NODE_TYPES)}"
                      f" inside the chain, got {nd.type!r}")
        if nodes[0].vinf_km_s is None:
            _fail(("nodes", 0, "vinf_km_s"), "must be a number (departure)")
        if len(self.tof_bounds_days) != n - 1:
            _fail(("tof_bounds_days",), f"needs one interval per leg ({n - 1}), got "
                  f"{len(self.tof_bounds_days)}")
        lo_span, hi_span = de421.ephemeris().span_mjd2000
        spans = self._node_spans()
        t_end = spans[-1][1]
        if self.t0_bounds_mjd2000[0] < lo_span or t_end > hi_span:
            _fail(("t0_bounds_mjd2000",), f"epochs [{self.t0_bounds_mjd2000[0]}, {t_end}] "
                  f"MJD2000 (with tof_bounds_days and the stays) leave DE421's span "
                  f"[{lo_span:.1f}, {hi_span:.1f}]")
        if self.max_mission_days is not None:
            shortest = sum(b[0] for b in self.tof_bounds_days) + sum(
                nd.stay_bounds_days[0] for nd in nodes if nd.stay_bounds_days)
            if shortest > self.max_mission_days:
                _fail(("max_mission_days",), f"{self.max_mission_days} is below the shortest "
                      f"mission the bounds allow ({shortest} days)")
        own = self._own_bodies()
        for i, nd in enumerate(nodes):
            if nd.body:
                self._check_body(i, nd.body, own, spans[i])
        for name, d in (self.bodies or {}).items():
            bodies.register(name, d, ("bodies", name))

    def __hash__(self):
        # hashable with a bodies dict too (frozen dataclasses hash their fields)
        return hash((self.name, self.nodes, self.spacecraft, self.t0_bounds_mjd2000,
                     self.tof_bounds_days, self.m_f_bounds_kg, self.mu_sun_km3_s2,
                     self.ephemeris, self.integration_tol, self.notes, self.max_mission_days,
                     tuple(sorted((self.bodies or {}).items()))))

    def _node_spans(self) -> list:
        """[(earliest, latest)] MJD2000 at which each node's body is evaluated (arrival to
        the end of the longest stay), from the chi bounds."""
        lo, hi = self.t0_bounds_mjd2000
        out = []
        for j, nd in enumerate(self.nodes):
            if j:
                lo, hi = lo + self.tof_bounds_days[j - 1][0], hi + self.tof_bounds_days[j - 1][1]
            stay = nd.stay_bounds_days or (0.0, 0.0)
            out.append((lo, hi + stay[1]))
            lo, hi = lo + stay[0], hi + stay[1]
        return out

    def _own_bodies(self) -> dict:
        """name.lower() -> (name, BodyDefinition) of `bodies`, each checked registrable."""
        own = {}
        for name, d in (self.bodies or {}).items():
            if name.lower() in own:
                _fail(("bodies", name), f"the same name as {own[name.lower()][0]!r} (names "
                      "are case-insensitive)")
            bodies.check_registrable(name, d, ("bodies", name))
            own[name.lower()] = (name, d)
        return own

    def _check_body(self, i: int, body: str, own: dict, span: tuple):
        """The node's body is known to the problem and gives states over its span."""
        key = body.lower()
        if key in de421.BODIES:
            return                     # DE421's span: checked on the whole mission
        if key in own:
            name, d = own[key]
            where = ("bodies", name) + (("spk", "path") if d.spk is not None else (
                "elements", "epoch_jd_tdb" if d.elements.epoch_jd_tdb is not None
                else "epoch_mjd2000"))
        elif small_bodies.known(body):
            name, d, where = body, small_bodies.definition(body), ("nodes", i, "body")
            if d is None:
                _fail(where, f"{body!r} has no elements in small_bodies.json")
        else:
            _fail(("nodes", i, "body"), f"{body!r} is unknown: not a DE421 body "
                  f"({', '.join(sorted(de421.BODIES))}), a catalogued small body "
                  f"(small_bodies.json: {', '.join(small_bodies.catalogue()['bodies'])}) "
                  "nor declared under bodies")
        try:
            bodies.check_span(d, span[0], span[1], name)
        except EpochOutOfRange as exc:
            _fail(where, f"{exc} (nodes[{i}] from t0_bounds_mjd2000, tof_bounds_days and "
                  "the stays)")

    @property
    def n_legs(self) -> int:
        """The number of legs, len(nodes) - 1."""
        return len(self.nodes) - 1

    def leg_problem(self, t0_mjd2000: float, tof_days: float, leg: int = 0) -> LegProblem:
        """The fixed-epoch TPBVP of one departure -> rendezvous leg.

        Parameters
        ----------
        t0_mjd2000 : float
            Departure epoch [MJD2000, TDB].
        tof_days : float
            Time of flight [d].
        leg : int, optional
            Unused: only single-leg problems are supported here.

        Returns
        -------
        LegProblem
            Body states from the ephemeris [km, km/s], TOF [s] and the spacecraft.

        Raises
        ------
        NotImplementedError
            For a problem that is not one departure -> rendezvous leg (chains: multileg).
        """
        if self.n_legs != 1 or self.nodes[1].type != "rendezvous":
            raise NotImplementedError("only departure -> rendezvous is solved so far")
        dep, arr = self.nodes[0], self.nodes[1]
        r0, v0, _ = body_state(dep.body, t0_mjd2000)
        rf, vf, _ = body_state(arr.body, t0_mjd2000 + tof_days)
        sc = self.spacecraft
        return LegProblem(tuple(r0), tuple(v0), tuple(rf), tuple(vf), tof_days * DAY_S,
                          sc.m0_kg, sc.thrust_n, sc.isp_s, self.mu_sun_km3_s2, sc.g0_m_s2,
                          dep.vinf_km_s, dep.vinf_direction, tol=self.integration_tol)

    def to_dict(self) -> dict:
        """JSON-able (an infinite m_f bound is written as null; max_mission_days and bodies
        only when set, so older definitions round-trip unchanged).

        Returns
        -------
        dict
            from_dict's input.
        """
        sc = self.spacecraft
        d = {
            "name": self.name,
            "nodes": [nd.to_dict() for nd in self.nodes],
            "spacecraft": {"m0_kg": sc.m0_kg, "thrust_n": sc.thrust_n, "isp_s": sc.isp_s,
                           "g0_m_s2": sc.g0_m_s2},
            "t0_bounds_mjd2000": [float(x) for x in self.t0_bounds_mjd2000],
            "tof_bounds_days": [[float(x) for x in b] for b in self.tof_bounds_days],
            "m_f_bounds_kg": [None if not math.isfinite(x) else float(x) for x in self.m_f_bounds_kg],
            "mu_sun_km3_s2": self.mu_sun_km3_s2, "ephemeris": self.ephemeris,
            "integration_tol": self.integration_tol, "notes": self.notes,
        }
        if self.max_mission_days is not None:
            d["max_mission_days"] = float(self.max_mission_days)
        if self.bodies is not None:
            d["bodies"] = {name: b.to_dict() for name, b in self.bodies.items()}
        return d

    @classmethod
    def from_dict(cls, d: dict, base_dir: str | None = None) -> "InterplanetaryProblem":
        """A validated problem from plain data (to_dict's form; a null m_f bound is inf); its
        bodies are registered with the ephemeris.

        Parameters
        ----------
        d : dict
            The problem's fields; name, nodes, spacecraft, t0_bounds_mjd2000 and tof_bounds_days
            are required.
        base_dir : str, optional
            The directory relative SPK kernel paths are taken from (the problem file's);
            None: the current directory.

        Returns
        -------
        InterplanetaryProblem
            The validated problem.

        Raises
        ------
        FieldError
            For the first unknown, missing or invalid field, its path relative to the
            definition (e.g. ("nodes", 1, "body")), the message starting with it.
        """
        if base_dir is not None:
            d = resolve_kernel_paths(d, base_dir)
        return validate(cls, d)

    def with_spacecraft(self, **kw) -> "InterplanetaryProblem":
        """The same problem with some spacecraft fields replaced.

        Parameters
        ----------
        **kw
            Spacecraft fields (m0_kg, thrust_n, isp_s, g0_m_s2).

        Returns
        -------
        InterplanetaryProblem
            A new, validated problem.
        """
        return replace(self, spacecraft=replace(self.spacecraft, **kw))


# The schema of a two-body problem's `definition` section (for a schema generator:
# pydantic.TypeAdapter(DEFINITION).json_schema())
DEFINITION = InterplanetaryProblem


def earth_mars() -> InterplanetaryProblem:
    """Paper 001 section 4.1: v_inf0 0.2 km/s (free direction), rendezvous with Mars.

    Returns
    -------
    InterplanetaryProblem
        "paper001-earth-mars": 1500 kg, 0.33 N, 3800 s, t0 in [4000, 4300] MJD2000, TOF in
        [200, 500] d.
    """
    return InterplanetaryProblem(
        name="paper001-earth-mars",
        nodes=(Node("departure", "earth", 0.2), Node("rendezvous", "mars")),
        spacecraft=Spacecraft(m0_kg=1500.0, thrust_n=0.33, isp_s=3800.0),
        t0_bounds_mjd2000=(4000.0, 4300.0), tof_bounds_days=((200.0, 500.0),),
        m_f_bounds_kg=(500.0, 1500.0),
        notes="Paper: energy 4265.75 -> 4719.02 (1287 kg); fuel 4260.62 -> 4735.1, 1295.04 kg")
