"""Problem data of paper 001 section 4 (two-body interplanetary transfers), validated.

A problem is a chain of nodes (departure, rendezvous, ...) with the spacecraft and the bounds
of the parametric optimisation variables chi (departure epoch t0 [MJD2000, TDB], times of
flight [days], final mass [kg]). Bodies are DE421 planets or catalogued small bodies
(ephemeris package); frame ICRF, units km, km/s, kg, s, N.

Single legs (departure -> rendezvous) go through leg_problem() and leg_shooting / leg_route;
chains with the node types of Table 1 (free point, flyby, rendezvous with a stay, gravity
assist) go through multileg.chain_problem() and chain_shooting / chain_route. to_dict() /
from_dict() give a JSON-able round trip; every validation error names the offending field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from orbit_opt.constants import DAY_S
from orbit_opt.ephemeris import MU_SUN_KM3_S2, body_state, de421, small_bodies
from orbit_opt.errors import ProblemError
from orbit_opt.interplanetary.leg_shooting import LegProblem
from orbit_opt.spacecraft import Spacecraft

NODE_TYPES = ("departure", "free_point", "flyby", "rendezvous", "gravity_assist", "arrival")
FINAL_NODE_TYPES = ("rendezvous", "arrival", "flyby")
INTERIOR_NODE_TYPES = ("free_point", "flyby", "rendezvous", "gravity_assist")
# Planetary GM [km^3/s^2] for gravity assists (DE421 header values, system GM for Mars/Venus)
BODY_MU_KM3_S2 = {"mercury": 22032.09, "venus": 324858.59, "earth": 398600.436,
                  "mars": 42828.376, "jupiter": 126712764.8, "saturn": 37940585.2}


def body_known(name: str) -> bool:
    """Whether `name` is a DE421 body or a catalogued small body.

    Parameters
    ----------
    name : str
        A body name (DE421: case-insensitive, e.g. "mars"; small bodies as in
        small_bodies.json, e.g. "apophis", "1991 VG").

    Returns
    -------
    bool
        False for a non-string too.
    """
    return isinstance(name, str) and (name.lower() in de421.BODIES or small_bodies.known(name))


def _positive(name, v):
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
        raise ProblemError(f"{name} must be a positive finite number, got {v!r}")


def _interval(name, b):
    try:
        lo, hi = (float(x) for x in b)
    except (TypeError, ValueError):
        raise ProblemError(f"{name} must be a (low, high) pair, got {b!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ProblemError(f"{name} must satisfy low <= high (finite), got {b!r}")


@dataclass(frozen=True)
class Node:
    """One node of a chain (paper 001 Table 1), validated on construction.

    Parameters
    ----------
    type : str
        One of NODE_TYPES: "departure", "free_point", "flyby", "rendezvous",
        "gravity_assist", "arrival".
    body : str or None
        The body (body_known); None (or "") for a free point.
    vinf_km_s : float or None, optional
        |v_inf| [km/s] of a departure or a final flyby (>= 0); None: free (final flyby).
    vinf_direction : tuple of 3 float or None, optional
        Fixed v_inf direction (non-zero, any length); None: free (transversality).
    stay_bounds_days : tuple (float, float) or None, optional
        Interior rendezvous: chi bounds of the stay [days], low >= 0.
    rp_bounds_km : tuple (float, float) or None, optional
        Gravity assist (required there, only there): chi bounds of the pericentre radius r_p
        [km], low = r_p,min > 0.
    mu_body_km3_s2 : float or None, optional
        Gravity assist: the body's GM [km^3/s^2]; default BODY_MU_KM3_S2.

    Raises
    ------
    ProblemError
        For any invalid field (named "node.<field>").
    """
    type: str
    body: str | None                       # None for a free point
    vinf_km_s: float | None = 0.0          # departure / final flyby; None: free (final flyby)
    vinf_direction: tuple | None = None    # None: free (transversality)
    stay_bounds_days: tuple | None = None  # interior rendezvous: chi bounds of the stay
    rp_bounds_km: tuple | None = None      # gravity assist: chi bounds of r_p (low = r_p,min)
    mu_body_km3_s2: float | None = None    # gravity assist (default BODY_MU_KM3_S2)

    def __post_init__(self):
        if self.type not in NODE_TYPES:
            raise ProblemError(f"node.type must be one of {NODE_TYPES}, got {self.type!r}")
        if self.type == "free_point":
            if self.body not in (None, ""):
                raise ProblemError(f"node.body must be None for a free point, got {self.body!r}")
        elif not body_known(self.body):
            raise ProblemError(f"node.body {self.body!r} is unknown (DE421: "
                               f"{sorted(de421.BODIES)}; small bodies: small_bodies.json)")
        v = self.vinf_km_s
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ProblemError(f"node.vinf_km_s must be a finite number >= 0, got {v!r}")
        if self.vinf_direction is not None:
            d = np.asarray(self.vinf_direction, float)
            if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
                raise ProblemError(f"node.vinf_direction must be a non-zero finite 3-vector, "
                                   f"got {self.vinf_direction!r}")
        if self.stay_bounds_days is not None:
            if self.type != "rendezvous":
                raise ProblemError("node.stay_bounds_days is only for a rendezvous")
            _interval("node.stay_bounds_days", self.stay_bounds_days)
            if self.stay_bounds_days[0] < 0:
                raise ProblemError(f"node.stay_bounds_days must be >= 0, got {self.stay_bounds_days!r}")
        if self.type == "gravity_assist":
            if self.rp_bounds_km is None:
                raise ProblemError("node.rp_bounds_km is required for a gravity_assist")
            _interval("node.rp_bounds_km", self.rp_bounds_km)
            if self.rp_bounds_km[0] <= 0:
                raise ProblemError(f"node.rp_bounds_km must be positive, got {self.rp_bounds_km!r}")
            mu = self.mu_body
            if not (mu and math.isfinite(mu) and mu > 0):
                raise ProblemError(f"node.mu_body_km3_s2 must be positive for {self.body!r}")
        elif self.rp_bounds_km is not None:
            raise ProblemError("node.rp_bounds_km is only for a gravity_assist")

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
        """A Node from plain data, errors prefixed by `where`.

        Parameters
        ----------
        d : dict
            Node fields (to_dict's form; lists become tuples).
        where : str, optional
            The node's path in the problem, e.g. "nodes[2]".

        Returns
        -------
        Node
            The validated node.

        Raises
        ------
        ProblemError
            For unknown or invalid fields, named under `where`.
        """
        known = {"type", "body", "vinf_km_s", "vinf_direction", "stay_bounds_days",
                 "rp_bounds_km", "mu_body_km3_s2"}
        extra = set(d) - known
        if extra:
            raise ProblemError(f"{where}: unknown field(s) {sorted(extra)}")
        kw = dict(d)
        for k in ("vinf_direction", "stay_bounds_days", "rp_bounds_km"):
            if kw.get(k) is not None:
                kw[k] = tuple(kw[k])
        try:
            return cls(**kw)
        except ProblemError as e:
            raise ProblemError(f"{where}: {e}".replace(f"{where}: node.", f"{where}.")) from None
        except TypeError as e:
            raise ProblemError(f"{where}: {e}") from None


@dataclass(frozen=True)
class InterplanetaryProblem:
    """A paper 001 two-body problem: the node chain, the spacecraft and the chi bounds.

    chi = (t0 [MJD2000], TOF of each leg [days], stay of each interior rendezvous [days], r_p of
    each gravity assist [km]) (multileg.chi_names).

    Parameters
    ----------
    name : str
        Non-empty.
    nodes : tuple of Node
        First a departure, last a rendezvous, arrival or flyby, interior ones of
        INTERIOR_NODE_TYPES.
    spacecraft : Spacecraft
        m0 [kg], T_max [N], Isp [s], g0 [m/s^2].
    t0_bounds_mjd2000 : tuple (float, float)
        chi bounds of the departure epoch [MJD2000, TDB].
    tof_bounds_days : tuple of (float, float)
        chi bounds of each leg's time of flight [days], one per leg, low > 0.
    m_f_bounds_kg : tuple (float, float), optional
        Bounds of the final mass [kg] (the upper may be inf).
    mu_sun_km3_s2 : float, optional
        The Sun's GM [km^3/s^2] (default DE421's).
    ephemeris : str, optional
        Only "de421".
    integration_tol : float, optional
        heyoka tolerance of the legs.
    notes : str, optional
        Free text (e.g. the paper's numbers).
    max_mission_days : float or None, optional
        Launch to last node [days] (sum of TOFs and stays), a linear constraint of the NLP.

    Raises
    ------
    ProblemError
        For any invalid field, including epochs outside DE421's span or a max_mission_days
        below the shortest mission the bounds allow.
    """
    name: str
    nodes: tuple                       # Node, first 'departure'
    spacecraft: Spacecraft
    t0_bounds_mjd2000: tuple           # chi_t^0
    tof_bounds_days: tuple             # one (low, high) per leg
    m_f_bounds_kg: tuple = (0.0, math.inf)
    mu_sun_km3_s2: float = MU_SUN_KM3_S2
    ephemeris: str = "de421"
    integration_tol: float = 1e-13
    notes: str = ""
    max_mission_days: float | None = None   # launch to last node (sum of TOFs and stays)

    def __post_init__(self):
        if not self.name:
            raise ProblemError("name must be non-empty")
        if len(self.nodes) < 2:
            raise ProblemError("nodes must hold at least a departure and an arrival")
        if self.nodes[0].type != "departure":
            raise ProblemError(f"nodes[0].type must be 'departure', got {self.nodes[0].type!r}")
        if self.nodes[-1].type not in FINAL_NODE_TYPES:
            raise ProblemError(f"nodes[-1].type must end the chain, got {self.nodes[-1].type!r}")
        for i, nd in enumerate(self.nodes[1:-1], 1):
            if nd.type not in INTERIOR_NODE_TYPES:
                raise ProblemError(f"nodes[{i}].type must be one of {INTERIOR_NODE_TYPES}, "
                                   f"got {nd.type!r}")
        if self.nodes[0].vinf_km_s is None:
            raise ProblemError("nodes[0].vinf_km_s must be a number (departure)")
        for i, nd in enumerate(self.nodes):
            if nd.body and small_bodies.known(nd.body) and \
                    small_bodies._entry(nd.body).get("elements") is None:
                raise ProblemError(f"nodes[{i}].body {nd.body!r} has no elements in "
                                   f"small_bodies.json")
        _interval("t0_bounds_mjd2000", self.t0_bounds_mjd2000)
        if len(self.tof_bounds_days) != len(self.nodes) - 1:
            raise ProblemError(f"tof_bounds_days needs one interval per leg "
                               f"({len(self.nodes) - 1}), got {len(self.tof_bounds_days)}")
        for k, b in enumerate(self.tof_bounds_days):
            _interval(f"tof_bounds_days[{k}]", b)
            if b[0] <= 0:
                raise ProblemError(f"tof_bounds_days[{k}] must be positive, got {b!r}")
        lo_span, hi_span = de421.ephemeris().span_mjd2000
        t_end = self.t0_bounds_mjd2000[1] + sum(b[1] for b in self.tof_bounds_days) + sum(
            nd.stay_bounds_days[1] for nd in self.nodes if nd.stay_bounds_days)
        if self.t0_bounds_mjd2000[0] < lo_span or t_end > hi_span:
            raise ProblemError(f"t0_bounds_mjd2000 / tof_bounds_days: epochs "
                               f"[{self.t0_bounds_mjd2000[0]}, {t_end}] MJD2000 leave DE421's "
                               f"span [{lo_span:.1f}, {hi_span:.1f}]")
        lo, hi = self.m_f_bounds_kg
        if not (math.isfinite(lo) and not math.isnan(hi) and lo <= hi):
            raise ProblemError(f"m_f_bounds_kg must satisfy low <= high, got {self.m_f_bounds_kg!r}")
        _positive("mu_sun_km3_s2", self.mu_sun_km3_s2)
        _positive("integration_tol", self.integration_tol)
        if self.ephemeris != "de421":
            raise ProblemError(f"ephemeris must be 'de421', got {self.ephemeris!r}")
        if self.max_mission_days is not None:
            _positive("max_mission_days", self.max_mission_days)
            shortest = sum(b[0] for b in self.tof_bounds_days) + sum(
                nd.stay_bounds_days[0] for nd in self.nodes if nd.stay_bounds_days)
            if shortest > self.max_mission_days:
                raise ProblemError(f"max_mission_days {self.max_mission_days} is below the "
                                   f"shortest mission the bounds allow ({shortest} days)")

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
        """JSON-able (an infinite m_f bound is written as null; max_mission_days only when
        set, so older definitions round-trip unchanged).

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
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "InterplanetaryProblem":
        """A validated problem from plain data (to_dict's form; a null m_f bound is inf).

        Parameters
        ----------
        d : dict
            The problem's fields; name, nodes, spacecraft, t0_bounds_mjd2000 and tof_bounds_days
            are required.

        Returns
        -------
        InterplanetaryProblem
            The validated problem.

        Raises
        ------
        ProblemError
            For unknown, missing or invalid fields.
        """
        if not isinstance(d, dict):
            raise ProblemError(f"problem must be a dict, got {type(d).__name__}")
        known = {"name", "nodes", "spacecraft", "t0_bounds_mjd2000", "tof_bounds_days",
                 "m_f_bounds_kg", "mu_sun_km3_s2", "ephemeris", "integration_tol", "notes",
                 "max_mission_days"}
        extra = set(d) - known
        if extra:
            raise ProblemError(f"unknown field(s) {sorted(extra)}")
        for k in ("name", "nodes", "spacecraft", "t0_bounds_mjd2000", "tof_bounds_days"):
            if k not in d:
                raise ProblemError(f"{k} is missing")
        if not isinstance(d["nodes"], (list, tuple)):
            raise ProblemError("nodes must be a list")
        nodes = tuple(Node.from_dict(n, f"nodes[{i}]") for i, n in enumerate(d["nodes"]))
        try:
            sc = Spacecraft(**d["spacecraft"])
        except TypeError as e:
            raise ProblemError(f"spacecraft: {e}") from None
        mfb = d.get("m_f_bounds_kg", [0.0, None])
        mfb = tuple(math.inf if x is None else x for x in mfb)
        kw = {k: d[k] for k in ("mu_sun_km3_s2", "ephemeris", "integration_tol", "notes",
                                "max_mission_days") if k in d}
        return cls(name=d["name"], nodes=nodes, spacecraft=sc,
                   t0_bounds_mjd2000=tuple(d["t0_bounds_mjd2000"]),
                   tof_bounds_days=tuple(tuple(b) for b in d["tof_bounds_days"]),
                   m_f_bounds_kg=mfb, **kw)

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
