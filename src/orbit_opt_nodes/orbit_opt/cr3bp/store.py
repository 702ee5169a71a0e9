"""Solution files for the CR3BP transfers (orbit_opt/solutions/paper001-<case>.json).

Units in the file: CR3BP length and time units (mu, length_unit_km, time_unit_s given),
mass in kg. Costates are scaled so that the cost J = m0 - m_f is in kg:
lambda_r [kg / L], lambda_v [kg TU / L], lambda_m [-]; then with c = Isp g0 in L/TU and
T = T_max in kg L / TU^2,
    rho = 1 - c |lambda_v| / m - lambda_m,   u = 1 if rho < 0 else 0,
    alpha = -lambda_v / |lambda_v|
    r' = v, v' = g1(r) + g2(v) + (T u / m) alpha, m' = -T u / c                (eqs. 1, 31-34)
    lambda_r' = -G1^T lambda_v, lambda_v' = -lambda_r - G2^T lambda_v,
    lambda_m' = -T u |lambda_v| / m^2                                            (eqs. 39-41)
All numbers are stored in full double precision (repr round trip).
"""
from __future__ import annotations

import json
import os

import numpy as np

from orbit_opt.solutions import SOLUTIONS_DIR


def solution_path(case: str) -> str:
    """The stored file of a CR3BP case.

    Parameters
    ----------
    case : str
        The case without the "paper001-" prefix (e.g. "l1halo-l2halo").

    Returns
    -------
    str
        SOLUTIONS_DIR/paper001-<case>.json.
    """
    return os.path.join(SOLUTIONS_DIR, f"paper001-{case}.json")


def _f(v):
    return [float(x) for x in np.asarray(v, float).ravel()]


def build_record(problem, chi, res, extra: dict | None = None, spiral: dict | None = None,
                 departure: dict | None = None) -> dict:
    """The stored-solution record of a CR3BP transfer at chi (the module's units).

    Parameters
    ----------
    problem : HaloToHaloProblem | CircularToHaloProblem | GtoToHaloProblem
        The transfer.
    chi : array (n,)
        The parametric vector, in the problem's chi_names order.
    res : LegResult
        The converged leg at chi (internal units: m_f in m0, z = lambda(t0) per m0, and with
        multiple shooting the interior nodes' 14-vectors).
    extra : dict, optional
        More keys, added last.
    spiral : dict, optional
        The "spiral" entry (default: problem.spiral_record(chi) where there is one).
    departure : dict, optional
        The "departure" entry (default: problem.departure_record(chi)).

    Returns
    -------
    dict
        problem (every bound, given or derived), derived (the bounds of "problem" that the
        definition left out and were derived, e.g. {"tau_h1_bounds": [0, T_h]}: the rest
        were given), dynamics "cr3bp", mu, length_unit_km, time_unit_s, spacecraft, departure,
        arrival, legs (one per shooting segment: t0, t1 [TU], x0 [r, v, m kg], lambda0 with J
        in kg), m_f_kg, switch_times [TU], chi by name, tof_days, residual_norm (and spiral,
        total_days after a spiral).
    """
    c = problem.constants
    sc = problem.spacecraft
    m0 = sc.m0_kg
    x0, xf, tof = problem.boundary(chi)
    x0 = np.asarray(x0, float)
    # a leg that starts lighter (after a spiral) carries its mass [m0 units] in x0[6]
    leg_m0 = float(x0[6] * m0) if len(x0) > 6 else m0
    legs = _legs(problem, x0[:6], leg_m0, tof, res, m0)
    rec = dict(
        problem=problem.spec(),
        derived={k: _f(getattr(problem, k)) for k in getattr(problem, "derived", ())},
        dynamics="cr3bp",
        mu=float(c.mu), length_unit_km=float(c.length_km), time_unit_s=float(c.time_s),
        time_unit_name=c.name,
        spacecraft=dict(m0_kg=float(m0), thrust_n=float(sc.thrust_n), isp_s=float(sc.isp_s),
                        g0_m_s2=float(sc.g0_m_s2)),
        departure=departure or problem.departure_record(chi),
        arrival=problem.arrival_record(chi),
        legs=legs,
        m_f_kg=float(res.m_f * m0),
        switch_times=_f(res.switch_times),
        chi=dict(zip(problem.chi_names, _f(chi))),
        tof_days=float(c.tu_to_days(tof)),
        residual_norm=float(res.residual_norm),
    )
    if spiral is None and hasattr(problem, "spiral_record"):
        spiral = problem.spiral_record(chi)
    if spiral is not None:
        rec["spiral"] = spiral
        rec["total_days"] = float(c.tu_to_days(float(spiral["duration"]) + float(tof)))
    if extra:
        rec.update(extra)
    return rec


def _legs(problem, x0, leg_m0, tof, res, m0):
    """One leg [t0, t1] per shooting segment: x0 [r, v (nondimensional), m kg], lambda0 [7]
    (J in kg). Single shooting: one leg. Multiple shooting (res.z = lambda(t0) and the
    14-vectors at the interior nodes, segmented_leg.py): the segments in order, each with its
    own node state, so a checker can re-propagate each one and test the continuity.
    """
    z = np.asarray(res.z, float)
    lam0 = z[:7].copy()
    lam0[:6] *= m0
    legs = [dict(t0=0.0, t1=float(tof), x0=_f(x0) + [float(leg_m0)], lambda0=_f(lam0),
                 law=res.law, initial_throttle=float(res.initial_throttle))]
    n_nodes = (len(z) - 7) // 14
    if n_nodes <= 0:
        return legs
    ts = np.linspace(0.0, float(tof), n_nodes + 2)
    legs[0]["t1"] = float(ts[1])
    for k in range(n_nodes):
        y = z[7 + 14 * k: 7 + 14 * (k + 1)]
        lam = y[7:14].copy()
        lam[:6] *= m0
        legs.append(dict(t0=float(ts[k + 1]), t1=float(ts[k + 2]),
                         x0=_f(y[0:6]) + [float(y[6] * m0)], lambda0=_f(lam), law=res.law))
    return legs


def save(case: str, record: dict, path: str | None = None) -> str:
    """Write a record (indented, full precision).

    Parameters
    ----------
    case : str
        The case without the "paper001-" prefix.
    record : dict
        The record (build_record's format).
    path : str, optional
        The file; default solution_path(case).

    Returns
    -------
    str
        The path written.
    """
    path = path or solution_path(case)
    with open(path, "w") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
    return path


def load(case: str, path: str | None = None) -> dict:
    """A stored CR3BP record.

    Parameters
    ----------
    case : str
        The case without the "paper001-" prefix.
    path : str, optional
        The file; default solution_path(case).

    Returns
    -------
    dict
        The record.
    """
    with open(path or solution_path(case)) as f:
        return json.load(f)
