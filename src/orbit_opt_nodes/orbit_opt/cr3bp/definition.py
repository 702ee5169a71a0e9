"""CR3BP transfer problems <-> their definition dicts (the problem file's and the wire's
`definition`): spacecraft kg / N / s, halos by libration point and A_z km, TOF bounds in days,
phases in TU, angles in rad. from_definition picks the problem type by `type`
(halo_to_halo, circular_to_halo, gto_to_halo); every error names the field
(`definition.departure.az_km: ...`).
"""
from __future__ import annotations

from orbit_opt.cr3bp.gto import GtoToHaloProblem
from orbit_opt.cr3bp.problem import (
    CircularToHaloProblem,
    HaloSpec,
    HaloToHaloProblem,
    dv0_interval,
    finite_number,
    interval,
)
from orbit_opt.spacecraft import Spacecraft

# ---- plain-data definitions (the pipeline's definition_json) ---------------------------------
DEFINITION_TYPES = ("halo_to_halo", "circular_to_halo", "gto_to_halo")

_GTO_KEYS = ("type", "perigee_altitude_km", "apogee_radius_km", "omega", "tau_max", "energy",
             "dv0_kick")

_SC_KEYS = ("m0_kg", "thrust_n", "isp_s")

_HALO_KEYS = ("libration_point", "az_km", "branch")

def _prefixed(where: str, fn, *a, **kw):
    """fn(*a, **kw) with a ValueError's message prefixed by the field path."""
    try:
        return fn(*a, **kw)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    except TypeError as exc:
        raise ValueError(f"{where}: {exc}") from None

def _mapping(where, d, keys, required):
    if not isinstance(d, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(d).__name__}")
    unknown = sorted(set(d) - set(keys))
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {', '.join(unknown)}; expected "
                         f"{', '.join(keys)}")
    missing = [k for k in required if k not in d]
    if missing:
        raise ValueError(f"{where}: missing field(s) {', '.join(missing)}")
    return d

def _spacecraft_from(d, where="spacecraft"):
    d = _mapping(where, d, _SC_KEYS + ("g0_m_s2",), _SC_KEYS)
    for k, v in d.items():
        _prefixed(f"{where}.{k}", finite_number, k, v)
    return _prefixed(where, Spacecraft, **d)

def _halo_from(d, where):
    d = _mapping(where, d, _HALO_KEYS, ("libration_point", "az_km"))
    return _prefixed(where, HaloSpec, **d)

def optional_definition_keys(d: dict) -> dict:
    """Definition keys left out while off, with their "off" values, for this departure type
    (so that `definition.<key>=...` overrides can switch them on).

    Parameters
    ----------
    d : dict
        A definition (its "type" is read).

    Returns
    -------
    dict
        gto_to_halo: dv0_bounds_km_s [0, 0] and dv0_in_chi False; circular_to_halo:
        dv0_bounds_km_s [0, 0]; otherwise {}.
    """
    if d.get("type") == "gto_to_halo":
        return {"dv0_bounds_km_s": [0.0, 0.0], "dv0_in_chi": False}
    return {"dv0_bounds_km_s": [0.0, 0.0]} if d.get("type") == "circular_to_halo" else {}

def from_definition(d: dict):
    """HaloToHaloProblem, CircularToHaloProblem or GtoToHaloProblem from a plain dict (JSON),
    the Earth-Moon system (EARTH_MOON constants). ValueError naming the field (dotted path) on
    bad input.

      {"type": "halo_to_halo", "name", "spacecraft": {m0_kg, thrust_n, isp_s},
       "departure": {libration_point, az_km, branch}, "arrival": {...},
       "tof_days": [lo, hi], "tau_h1_bounds": [lo, hi] | null, "tau_h2_bounds": ...}
      {"type": "circular_to_halo", "name", "spacecraft", "r0_km", "arrival", "tof_days",
       "omega_bounds", "inc_bounds", "theta_bounds" (rad), "tau_h_bounds" (TU) | null,
       "dv0_bounds_km_s" (the initial kick's magnitude, km/s; absent or [0, 0] = none)}
      {"type": "gto_to_halo", ...}: see _gto_from_definition.

    Parameters
    ----------
    d : dict
        The definition (spacecraft kg / N / s, A_z km, TOF days, phases TU, angles rad).

    Returns
    -------
    HaloToHaloProblem | CircularToHaloProblem | GtoToHaloProblem
        The validated problem (its halos computed).

    Raises
    ------
    ValueError
        On any unknown, missing or invalid field; the message starts with its dotted path.
    """
    if not isinstance(d, dict):
        raise ValueError(f"definition: expected a mapping, got {type(d).__name__}")
    kind = d.get("type")
    if kind not in DEFINITION_TYPES:
        raise ValueError(f"type: unknown {kind!r}; expected one of {', '.join(DEFINITION_TYPES)}")
    if kind == "gto_to_halo":
        return _gto_from_definition(d)
    if kind == "halo_to_halo":
        keys = ("type", "name", "spacecraft", "departure", "arrival", "tof_days",
                "tau_h1_bounds", "tau_h2_bounds")
        _mapping("definition", d, keys, ("name", "spacecraft", "departure", "arrival",
                                         "tof_days"))
        sc = _spacecraft_from(d["spacecraft"])
        dep = _halo_from(d["departure"], "departure")
        arr = _halo_from(d["arrival"], "arrival")
        # the halos are computed here: A_z without a halo solution is named by its side
        _prefixed("departure.az_km", dep.orbit)
        _prefixed("arrival.az_km", arr.orbit)
        kw = {k: d[k] for k in ("tof_days", "tau_h1_bounds", "tau_h2_bounds") if k in d}
        for k, v in kw.items():
            _prefixed(k, interval, k, v)
        return HaloToHaloProblem(name=d["name"], spacecraft=sc, departure=dep, arrival=arr,
                                 **{k: (None if v is None else tuple(v)) for k, v in kw.items()})
    keys = ("type", "name", "spacecraft", "r0_km", "arrival", "tof_days", "omega_bounds",
            "inc_bounds", "theta_bounds", "tau_h_bounds", "dv0_bounds_km_s")
    _mapping("definition", d, keys, ("name", "spacecraft", "r0_km", "arrival", "tof_days"))
    sc = _spacecraft_from(d["spacecraft"])
    arr = _halo_from(d["arrival"], "arrival")
    _prefixed("arrival.az_km", arr.orbit)
    kw = {k: d[k] for k in keys[5:] if k in d}
    for k, v in kw.items():
        if k == "dv0_bounds_km_s":
            _prefixed(k, dv0_interval, v)
        else:
            _prefixed(k, interval, k, v)
    r0 = _prefixed("r0_km", finite_number, "r0_km", d["r0_km"])
    # the dataclass' own errors name their field (r0_km inside the Earth, inverted bounds)
    return CircularToHaloProblem(
        name=d["name"], spacecraft=sc, r0_km=r0, arrival=arr,
        **{k: (None if v is None else tuple(v)) for k, v in kw.items()})

def _gto_from_definition(d):
    """{"type": "gto_to_halo", "name", "spacecraft", "departure": {"type": "gto",
    "perigee_altitude_km", "apogee_radius_km", "omega" (rad, null = searched), "tau_max" (TU),
    "energy" ("kepler" | "jacobi"), "dv0_kick" ([km/s, alpha0, delta0] given; absent or
    null = searched)}, "arrival", "tof_days", "tau_s_bounds", "tau_h_bounds", "segments",
    "dv0_bounds_km_s" (the perigee kick's magnitude, km/s; absent or [0, 0] = none),
    "dv0_in_chi" (true: the kick (dv0_km_s, alpha0, delta0) in chi, optimised by the NLP;
    absent or false = fixed by step (1))}"""
    keys = ("type", "name", "spacecraft", "departure", "arrival", "tof_days", "tau_s_bounds",
            "tau_h_bounds", "segments", "dv0_bounds_km_s", "dv0_in_chi")
    _mapping("definition", d, keys, ("name", "spacecraft", "departure", "arrival", "tof_days"))
    sc = _spacecraft_from(d["spacecraft"])
    dep = _mapping("departure", d["departure"], _GTO_KEYS, ("type", "perigee_altitude_km"))
    if dep["type"] != "gto":
        raise ValueError(f"departure.type: expected 'gto', got {dep['type']!r}")
    kw = {}
    for k in ("perigee_altitude_km", "apogee_radius_km", "tau_max"):
        if k in dep:
            kw[k] = _prefixed(f"departure.{k}", finite_number, k, dep[k])
    if dep.get("omega") is not None:
        kw["omega"] = _prefixed("departure.omega", finite_number, "omega", dep["omega"])
    if "energy" in dep:
        kw["energy"] = dep["energy"]
    if dep.get("dv0_kick") is not None:
        k = dep["dv0_kick"]
        if not isinstance(k, (list, tuple)) or len(k) != 3:
            raise ValueError(f"departure.dv0_kick: must be [dv0_km_s, alpha0, delta0], "
                             f"got {k!r}")
        kw["dv0_kick"] = tuple(_prefixed(f"departure.dv0_kick[{j}]", finite_number,
                                         f"dv0_kick[{j}]", v) for j, v in enumerate(k))
    if "dv0_bounds_km_s" in d:
        kw["dv0_bounds_km_s"] = _prefixed("dv0_bounds_km_s", dv0_interval, d["dv0_bounds_km_s"])
    if "dv0_in_chi" in d:
        if not isinstance(d["dv0_in_chi"], bool):
            raise ValueError(f"dv0_in_chi: must be true or false, got {d['dv0_in_chi']!r}")
        kw["dv0_in_chi"] = d["dv0_in_chi"]
    arr = _halo_from(d["arrival"], "arrival")
    _prefixed("arrival.az_km", arr.orbit)
    for k in ("tof_days", "tau_s_bounds", "tau_h_bounds"):
        if d.get(k) is not None:
            kw[k] = tuple(_prefixed(k, interval, k, d[k]))
    if "segments" in d:
        kw["segments"] = d["segments"]
    try:
        return GtoToHaloProblem(name=d["name"], spacecraft=sc, arrival=arr, **kw)
    except ValueError as exc:
        msg = str(exc)
        field_name = msg.split(" ", 1)[0]
        base = field_name.split("[", 1)[0]
        where = f"departure.{field_name}" if base in _GTO_KEYS else field_name
        raise ValueError(f"{where}: {msg}") from None

def _sc_dict(sc):
    return dict(m0_kg=float(sc.m0_kg), thrust_n=float(sc.thrust_n), isp_s=float(sc.isp_s))

def _halo_dict(h):
    return dict(libration_point=h.libration_point, az_km=float(h.az_km), branch=h.branch)

def to_definition(p) -> dict:
    """The plain dict from_definition reads (bounds as given or defaulted).

    Parameters
    ----------
    p : HaloToHaloProblem | CircularToHaloProblem | GtoToHaloProblem
        The problem.

    Returns
    -------
    dict
        Its definition; options that are off (the kick) are left out, so older definitions
        round-trip unchanged.
    """
    if type(p).__name__ == "GtoToHaloProblem":
        dep = dict(type="gto", perigee_altitude_km=float(p.perigee_altitude_km),
                   apogee_radius_km=float(p.apogee_radius_km), omega=p.omega,
                   tau_max=float(p.tau_max), energy=p.energy)
        kf = p.kick_fields()          # {} with the kick off: the definition as before
        if "dv0_kick" in kf:
            dep["dv0_kick"] = kf.pop("dv0_kick")
        return dict(type="gto_to_halo", name=p.name, spacecraft=_sc_dict(p.spacecraft),
                    departure=dep,
                    arrival=_halo_dict(p.arrival), tof_days=list(p.tof_days),
                    tau_s_bounds=list(p.tau_s_bounds), tau_h_bounds=list(p.tau_h_bounds),
                    segments=int(p.segments), **kf)
    if isinstance(p, HaloToHaloProblem):
        return dict(type="halo_to_halo", name=p.name, spacecraft=_sc_dict(p.spacecraft),
                    departure=_halo_dict(p.departure), arrival=_halo_dict(p.arrival),
                    tof_days=list(p.tof_days), tau_h1_bounds=list(p.tau_h1_bounds),
                    tau_h2_bounds=list(p.tau_h2_bounds))
    return dict(type="circular_to_halo", name=p.name, spacecraft=_sc_dict(p.spacecraft),
                r0_km=float(p.r0_km), arrival=_halo_dict(p.arrival), tof_days=list(p.tof_days),
                omega_bounds=list(p.omega_bounds), inc_bounds=list(p.inc_bounds),
                theta_bounds=list(p.theta_bounds), tau_h_bounds=list(p.tau_h_bounds),
                **p.kick_fields())
