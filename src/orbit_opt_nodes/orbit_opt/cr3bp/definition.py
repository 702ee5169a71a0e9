"""CR3BP transfer problems <-> their definition dicts (the problem file's and the wire's
`definition`), declared once as a pydantic schema: DEFINITION, the union of the three types
(halo_to_halo, circular_to_halo, gto_to_halo) picked by `type`; its JSON Schema is
`pydantic.TypeAdapter(DEFINITION).json_schema()`. Units: spacecraft kg / N / s, halos by
libration point and A_z km, TOF bounds in days, phases in TU, angles in rad, kicks in km/s.

from_definition checks a definition against its type's schema (unknown keys, types, ranges,
NaN, inverted bounds), then builds the problem, whose constructor keeps the physics checks (a
halo solution for each A_z, radii outside the Earth and inside the Moon's distance, a spiral
that does not burn the whole mass, a given kick inside its bounds); every error is a
FieldError whose path is relative to the definition (("departure", "az_km")) and whose
message starts with that dotted path ("departure.az_km: ...").

A phase bound the definition leaves out (or gives as null) is derived from the definition as
it stands: tau_h1_bounds / tau_h2_bounds / tau_h_bounds = one period [0, T_h] of their halo,
tau_s_bounds = [0, tau_max]. The definition keeps only what was given (to_definition writes
only that back); derived_values(d) lists what was derived, with its value.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import Field
from pydantic.dataclasses import dataclass

from orbit_opt.constants import G0_M_S2
from orbit_opt.cr3bp.gto import (
    GEO_RADIUS_KM,
    OMEGA_BOUNDS,
    TAU_MAX_TABLE7,
    Energy,
    GivenKick,
    GtoOmega,
    GtoToHaloProblem,
    Segments,
)
from orbit_opt.cr3bp.problem import (
    Branch,
    CircularToHaloProblem,
    HaloSpec,
    HaloToHaloProblem,
    KickBounds,
    LibrationPoint,
    TofDays,
    field_error,
)
from orbit_opt.schema import SECTION, Bool, Box, FieldError, Name, Positive, path_of, validate
from orbit_opt.spacecraft import Spacecraft


# ---- the schema ------------------------------------------------------------------------------
@dataclass(config=SECTION, kw_only=True)
class Halo:
    """A halo orbit of the Earth-Moon CR3BP about L1 or L2 (cr3bp.halo's convention: tau_h = 0
    at the reference x-z crossing, where |z| = A_z)."""
    libration_point: LibrationPoint
    """The libration point: "L1" or "L2"."""
    az_km: Positive
    """A_z [km]: |z| at the reference x-z crossing; it must have a halo solution (the L2
    family ends near 29 000 km)."""
    branch: Branch = "north"
    """"north" (z = +A_z at the reference crossing) or "south" (z = -A_z)."""


@dataclass(config=SECTION, kw_only=True)
class GtoDeparture:
    """A geostationary transfer orbit in the Earth-Moon plane (prograde), left at its perigee
    by a tangential maximum-thrust spiral (paper 001 section 5.5.2, step 1)."""
    type: Literal["gto"]
    """The departure type: "gto"."""
    perigee_altitude_km: Positive
    """Perigee altitude over the Earth's radius R_E = 6378.137 km [km]."""
    apogee_radius_km: Positive = GEO_RADIUS_KM
    """Apogee radius [km], above the perigee radius and below the Earth-Moon distance
    (default: the GEO radius)."""
    omega: GtoOmega | None = None
    """GTO orientation omega [rad] in [0, 2 pi] (synodic x axis to the apsidal line); null:
    searched (the spiral's end energy after tau_max maximised)."""
    tau_max: Positive = TAU_MAX_TABLE7
    """Spiral length of the omega search [TU] (default: Table 7's tau_s upper bound); the
    spiral must not burn the whole mass."""
    energy: Energy = "kepler"
    """The omega search's objective: "kepler" (geocentric two-body energy) or "jacobi"."""
    dv0_kick: GivenKick | None = None
    """A given perigee kick [dv0 km/s, alpha0 rad in [-pi, pi], delta0 rad in [-pi/2, pi/2]],
    dv0 inside dv0_bounds_km_s (which must be on); null: searched with omega when the kick is
    on."""


@dataclass(config=SECTION, kw_only=True)
class HaloToHaloDefinition:
    """Paper 001 section 5.5.3: from a point of one halo (tau_h1) to a rendezvous with a
    point of another (tau_h2); chi = (TOF, tau_h1, tau_h2)."""
    type: Literal["halo_to_halo"]
    """The definition type: "halo_to_halo"."""
    name: Name | None = None
    """The transfer's name; absent: the problem's name (filled in on load)."""
    spacecraft: Spacecraft
    """m0 [kg], T_max [N], Isp [s] (and g0 [m/s^2])."""
    departure: Halo
    """The departure halo."""
    arrival: Halo
    """The arrival halo."""
    tof_days: TofDays
    """Time-of-flight bounds [d], 0 < lower < upper."""
    tau_h1_bounds: Box | None = None
    """Bounds of the departure phase tau_h1 [TU]; absent or null: derived, one period
    [0, T_h] of the departure halo."""
    tau_h2_bounds: Box | None = None
    """Bounds of the arrival phase tau_h2 [TU]; absent or null: derived, one period [0, T_h]
    of the arrival halo."""


@dataclass(config=SECTION, kw_only=True)
class CircularToHaloDefinition:
    """Paper 001 section 5.5.1: from a geocentric circular orbit of radius r0 (node Omega,
    inclination i and argument of latitude theta free) to a halo point (tau_h); chi = (TOF,
    Omega, i, theta, tau_h) [+ the optional initial kick (dv0, alpha0, delta0)]."""
    type: Literal["circular_to_halo"]
    """The definition type: "circular_to_halo"."""
    name: Name | None = None
    """The transfer's name; absent: the problem's name (filled in on load)."""
    spacecraft: Spacecraft
    """m0 [kg], T_max [N], Isp [s] (and g0 [m/s^2])."""
    r0_km: Positive
    """Radius of the circular orbit [km], outside the Earth (6378.137 km) and below the
    Earth-Moon distance."""
    arrival: Halo
    """The arrival halo."""
    tof_days: TofDays
    """Time-of-flight bounds [d], 0 < lower < upper."""
    omega_bounds: Box = (0.0, 2.0 * math.pi)
    """Bounds of the node Omega [rad]."""
    inc_bounds: Box = (-math.pi / 2, math.pi / 2)
    """Bounds of the inclination i [rad]."""
    theta_bounds: Box = (0.0, 2.0 * math.pi)
    """Bounds of the argument of latitude theta [rad]."""
    tau_h_bounds: Box | None = None
    """Bounds of the arrival phase tau_h [TU]; absent or null: derived, one period [0, T_h]
    of the arrival halo."""
    dv0_bounds_km_s: KickBounds = (0.0, 0.0)
    """Bounds of the initial kick's magnitude [km/s], within [0, 5]; [0, 0]: no kick. With
    the kick on, chi gains (dv0 [km/s], alpha0 [rad], delta0 [rad]); the impulse costs no
    low-thrust propellant."""


@dataclass(config=SECTION, kw_only=True)
class GtoToHaloDefinition:
    """Paper 001 section 5.5.2: GTO -> tangential spiral (tau_s) -> fuel-optimal leg -> halo
    point (tau_h); chi = (TOF, tau_s, tau_h) [+ the kick with dv0_in_chi]."""
    type: Literal["gto_to_halo"]
    """The definition type: "gto_to_halo"."""
    name: Name | None = None
    """The transfer's name; absent: the problem's name (filled in on load)."""
    spacecraft: Spacecraft
    """m0 [kg], T_max [N], Isp [s] (and g0 [m/s^2])."""
    departure: GtoDeparture
    """The GTO and its spiral."""
    arrival: Halo
    """The arrival halo."""
    tof_days: TofDays
    """Time-of-flight bounds of the leg after the spiral [d], 0 < lower < upper."""
    tau_s_bounds: Box | None = None
    """Bounds of the spiral's duration tau_s [TU], within [0, tau_max]; absent or null:
    derived, [0, departure.tau_max]."""
    tau_h_bounds: Box | None = None
    """Bounds of the arrival phase tau_h [TU]; absent or null: derived, one period [0, T_h]
    of the arrival halo."""
    segments: Segments = 4
    """Multiple-shooting segments of the leg, 1 to 32."""
    dv0_bounds_km_s: KickBounds = (0.0, 0.0)
    """Bounds of the perigee kick's magnitude [km/s], within [0, 5]; [0, 0]: no kick. The
    impulse costs no low-thrust propellant."""
    dv0_in_chi: Bool = False
    """With the kick on: the kick (dv0 [km/s], alpha0 [rad], delta0 [rad]) in chi, optimised
    by the NLP; false: fixed by step (1) (or given as departure.dv0_kick)."""
    omega_in_chi: Bool = False
    """The GTO orientation omega [rad] in chi (its last component), chosen by the global
    stage and the NLP for the spiral actually flown; false: fixed by step (1) or given as
    departure.omega (which then must be null). The paper fixes it after step (1)."""
    omega_bounds: Box = OMEGA_BOUNDS
    """Bounds of omega [rad] with omega_in_chi; spanning 2 pi, omega is periodic."""


_SCHEMAS = {"halo_to_halo": HaloToHaloDefinition, "circular_to_halo": CircularToHaloDefinition,
            "gto_to_halo": GtoToHaloDefinition}
DEFINITION_TYPES = tuple(_SCHEMAS)

# The definition section: one of the three types, picked by `type`.
DEFINITION = Annotated[Union[HaloToHaloDefinition, CircularToHaloDefinition,
                             GtoToHaloDefinition], Field(discriminator="type")]

# GtoToHaloProblem's fields that the definition holds under `departure`
_GTO_DEPARTURE = ("perigee_altitude_km", "apogee_radius_km", "omega", "tau_max", "energy",
                  "dv0_kick")


# ---- definitions -> problems -----------------------------------------------------------------
def _moved(exc: FieldError, path: tuple) -> FieldError:
    """exc at another path (its text kept)."""
    text, head = str(exc), path_of(exc.path) + ": "
    return field_error(path, text[len(head):] if text.startswith(head) else text)


def _section(d):
    """d validated against its type's schema (the pydantic dataclass)."""
    if not isinstance(d, dict):
        raise FieldError(f"definition: expected a mapping, got {type(d).__name__}", ())
    if "type" not in d:
        raise field_error(("type",), f"missing field; expected one of "
                                     f"{', '.join(DEFINITION_TYPES)}")
    if d["type"] not in _SCHEMAS:
        raise field_error(("type",), f"unknown {d['type']!r}; expected one of "
                                     f"{', '.join(DEFINITION_TYPES)}")
    return validate(_SCHEMAS[d["type"]], d)


def _halo(h: Halo) -> HaloSpec:
    return HaloSpec(h.libration_point, h.az_km, h.branch)


def _problem(s):
    """The problem dataclass of a validated section (its constructor's FieldError moved to
    the definition's path)."""
    kw = dict(spacecraft=s.spacecraft, arrival=_halo(s.arrival),
              tof_days=s.tof_days)
    if s.name is not None:
        kw["name"] = s.name
    if s.type == "halo_to_halo":
        cls = HaloToHaloProblem
        kw.update(departure=_halo(s.departure), tau_h1_bounds=s.tau_h1_bounds,
                  tau_h2_bounds=s.tau_h2_bounds)
    elif s.type == "circular_to_halo":
        cls = CircularToHaloProblem
        kw.update(r0_km=s.r0_km, omega_bounds=s.omega_bounds, inc_bounds=s.inc_bounds,
                  theta_bounds=s.theta_bounds, tau_h_bounds=s.tau_h_bounds,
                  dv0_bounds_km_s=s.dv0_bounds_km_s)
    else:
        cls = GtoToHaloProblem
        kw.update({k: getattr(s.departure, k) for k in _GTO_DEPARTURE},
                  tau_s_bounds=s.tau_s_bounds, tau_h_bounds=s.tau_h_bounds,
                  segments=s.segments, dv0_bounds_km_s=s.dv0_bounds_km_s,
                  dv0_in_chi=s.dv0_in_chi, omega_in_chi=s.omega_in_chi,
                  omega_bounds=s.omega_bounds)
    try:
        return cls(**kw)
    except FieldError as exc:
        path = exc.path
        if cls is GtoToHaloProblem and path and path[0] in _GTO_DEPARTURE:
            path = ("departure",) + path
        raise _moved(exc, path) from None
    except ValueError as exc:       # not expected: every check names its field
        raise FieldError(f"definition: {exc}", ()) from None


def from_definition(d: dict):
    """HaloToHaloProblem, CircularToHaloProblem or GtoToHaloProblem from a definition (plain
    data: JSON / YAML), in the Earth-Moon system (EARTH_MOON constants).

    Parameters
    ----------
    d : dict
        The definition (DEFINITION's schema: spacecraft kg / N / s, A_z km, TOF days, phases
        TU, angles rad, kicks km/s); a phase bound left out is derived from the rest.

    Returns
    -------
    HaloToHaloProblem | CircularToHaloProblem | GtoToHaloProblem
        The validated problem (its halos computed; `derived` names the bounds it derived).

    Raises
    ------
    FieldError
        On any unknown, missing or invalid field, or a failed physics check: .path is the
        field's path in the definition and the message starts with it as a dotted path
        ("departure.az_km: no L2 halo of A_z = ... km (...)").
    """
    return _problem(_section(d))


def derived_values(definition: dict) -> dict:
    """The values derived for the bounds a definition leaves out (or gives as null), from the
    definition as it stands.

    Parameters
    ----------
    definition : dict
        A definition (from_definition's input).

    Returns
    -------
    dict
        Key -> [lower, upper], the key and units of the field it fills: tau_h1_bounds,
        tau_h2_bounds (halo_to_halo), tau_h_bounds [TU] (one period [0, T_h] of the halo),
        tau_s_bounds [TU] (gto_to_halo: [0, departure.tau_max]); a bound the definition gives
        is not in it. E.g. {"tau_h1_bounds": [0.0, 3.4085582006237156], ...}.

    Raises
    ------
    FieldError
        As from_definition, for an invalid definition.
    """
    p = from_definition(definition)
    return {k: [float(v) for v in getattr(p, k)] for k in p.derived}


def optional_definition_keys(d: dict) -> dict:
    """Definition keys that may be left out, with the values they take then, for this
    definition (so that `definition.<key>=...` overrides can set them): the options that are
    off, and the derived bounds (derived_values).

    Parameters
    ----------
    d : dict
        A valid definition.

    Returns
    -------
    dict
        gto_to_halo: dv0_bounds_km_s [0, 0], dv0_in_chi False, omega_in_chi False,
        omega_bounds [0, 2 pi], and tau_s_bounds, tau_h_bounds
        when derived; circular_to_halo: dv0_bounds_km_s [0, 0] and tau_h_bounds when derived;
        halo_to_halo: tau_h1_bounds, tau_h2_bounds when derived.

    Raises
    ------
    FieldError
        As from_definition, for an invalid definition.
    """
    out = {}
    if d.get("type") in ("circular_to_halo", "gto_to_halo"):
        out["dv0_bounds_km_s"] = [0.0, 0.0]
    if d.get("type") == "gto_to_halo":
        out["dv0_in_chi"] = False
        out["omega_in_chi"] = False
        out["omega_bounds"] = list(OMEGA_BOUNDS)
    out.update(derived_values(d))
    return out


# ---- problems -> definitions -----------------------------------------------------------------
def _sc_dict(sc):
    d = dict(m0_kg=float(sc.m0_kg), thrust_n=float(sc.thrust_n), isp_s=float(sc.isp_s))
    if float(sc.g0_m_s2) != G0_M_S2:
        d["g0_m_s2"] = float(sc.g0_m_s2)
    return d


def _halo_dict(h):
    return dict(libration_point=h.libration_point, az_km=float(h.az_km), branch=h.branch)


def _given(p, *names) -> dict:
    """The bounds among `names` that p was given (not derived), as lists."""
    return {n: list(getattr(p, n)) for n in names if n not in p.derived}


def to_definition(p) -> dict:
    """The definition from_definition reads back to an equal problem: the given fields only.

    Parameters
    ----------
    p : HaloToHaloProblem | CircularToHaloProblem | GtoToHaloProblem
        The problem.

    Returns
    -------
    dict
        Its definition: every field except the bounds it derived (p.derived, which a
        definition leaves out so that they follow the halo or tau_max) and the options that
        are off (the kick), so older definitions round-trip unchanged. The derived values
        are derived_values(to_definition(p)).
    """
    if isinstance(p, GtoToHaloProblem):
        dep = dict(type="gto", perigee_altitude_km=float(p.perigee_altitude_km),
                   apogee_radius_km=float(p.apogee_radius_km),
                   omega=None if p.omega is None else float(p.omega),
                   tau_max=float(p.tau_max), energy=p.energy)
        kf = p.kick_fields()          # {} with the kick off: the definition as before
        if "dv0_kick" in kf:
            dep["dv0_kick"] = kf.pop("dv0_kick")
        kf.update(p.omega_fields())   # {} with omega fixed; default bounds left out
        if kf.get("omega_bounds") == list(OMEGA_BOUNDS):
            del kf["omega_bounds"]
        return dict(type="gto_to_halo", name=p.name, spacecraft=_sc_dict(p.spacecraft),
                    departure=dep, arrival=_halo_dict(p.arrival), tof_days=list(p.tof_days),
                    **_given(p, "tau_s_bounds", "tau_h_bounds"), segments=int(p.segments),
                    **kf)
    if isinstance(p, HaloToHaloProblem):
        return dict(type="halo_to_halo", name=p.name, spacecraft=_sc_dict(p.spacecraft),
                    departure=_halo_dict(p.departure), arrival=_halo_dict(p.arrival),
                    tof_days=list(p.tof_days), **_given(p, "tau_h1_bounds", "tau_h2_bounds"))
    return dict(type="circular_to_halo", name=p.name, spacecraft=_sc_dict(p.spacecraft),
                r0_km=float(p.r0_km), arrival=_halo_dict(p.arrival), tof_days=list(p.tof_days),
                omega_bounds=list(p.omega_bounds), inc_bounds=list(p.inc_bounds),
                theta_bounds=list(p.theta_bounds), **_given(p, "tau_h_bounds"),
                **p.kick_fields())
