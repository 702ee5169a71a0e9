"""Message <-> core conversion, in one place. Nodes call only these."""
from __future__ import annotations

from dataclasses import asdict, fields

import numpy as np
from orbit_opt import problems as P
from orbit_opt_msgs import msg as M


def _fill(msg, data: dict):
    for k, v in data.items():
        setattr(msg, k, v)
    return msg


def orbit_to_msg(o: P.Orbit) -> M.ClassicalElements:
    return _fill(M.ClassicalElements(), {k: (bool(v) if isinstance(v, bool) else float(v))
                                         for k, v in asdict(o).items()})


def problem_to_msg(p: P.Problem) -> M.TransferProblem:
    m = M.TransferProblem()
    m.name = p.name
    m.description = p.description
    m.initial_orbit = orbit_to_msg(p.initial_orbit)
    m.final_orbit = orbit_to_msg(p.final_orbit)
    m.constrained_final = [bool(b) for b in p.constrained_final]
    m.spacecraft = _fill(M.Spacecraft(), {k: float(v) for k, v in asdict(p.spacecraft).items()})
    m.mu_km3_s2 = float(p.mu_km3_s2)
    m.du_km = float(p.du_km)
    m.bounds = M.ParameterBounds(names=list(P.PARAMETER_NAMES), lower=p.lower, upper=p.upper)
    m.cost_variant = p.cost_variant
    m.unit_costate = bool(p.unit_costate)
    m.de = _fill(M.DESettings(), asdict(p.de))
    m.refinement = _fill(M.RefinementSettings(), asdict(p.refinement))
    return m


def _msg_fields(msg) -> dict:
    return {name: getattr(msg, name) for name in msg.get_fields_and_field_types()}


def _settings_dict(msg, cls) -> dict:
    """Zero / empty numeric fields fall back to the core defaults; booleans and seed as given."""
    defaults = cls()
    out = {}
    for f in fields(cls):
        v = getattr(msg, f.name)
        d = getattr(defaults, f.name)
        if isinstance(d, bool) or f.name == "seed":
            out[f.name] = bool(v) if isinstance(d, bool) else int(v)
        elif isinstance(d, str):
            out[f.name] = v or d
        elif isinstance(d, int):
            out[f.name] = int(v) if v else d
        else:
            out[f.name] = float(v) if v else d
    return out


def problem_from_msg(m: M.TransferProblem) -> P.Problem:
    """Validated core Problem; raises ProblemError naming the field."""
    b = m.bounds
    if not (len(b.names) == len(b.lower) == len(b.upper)):
        raise P.ProblemError("bounds: names, lower and upper must have the same length")
    if len(set(b.names)) != len(b.names):
        raise P.ProblemError("bounds: duplicate parameter names")
    data = dict(
        name=m.name, description=m.description,
        initial_orbit=_msg_fields(m.initial_orbit), final_orbit=_msg_fields(m.final_orbit),
        constrained_final=[bool(x) for x in m.constrained_final],
        spacecraft=_msg_fields(m.spacecraft),
        mu_km3_s2=float(m.mu_km3_s2) or P.MU_EARTH_KM3_S2,
        du_km=float(m.du_km) or P.R_EARTH_KM,
        bounds={n: [float(lo), float(hi)] for n, lo, hi in zip(b.names, b.lower, b.upper)},
        cost_variant=m.cost_variant or "eq31",
        unit_costate=bool(m.unit_costate),
        de=_settings_dict(m.de, P.DESettings),
        refinement=_settings_dict(m.refinement, P.RefinementSettings),
    )
    return P.problem_from_dict(data)


def as_float_list(a) -> list:
    return [float(x) for x in np.asarray(a, float).ravel()]
