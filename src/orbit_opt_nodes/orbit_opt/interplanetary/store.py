"""Stored-solution format of paper 001 two-body solutions (solutions/<problem>.json).

Keys: problem, dynamics ("two_body_cartesian"), frame ("ICRF"), ephemeris ("de421"),
mu_sun_km3_s2, spacecraft {m0_kg, thrust_n, isp_s, g0_m_s2}, nodes [{type, body, t_mjd2000,
vinf_km_s, ...}], legs [{t0_mjd2000, t1_mjd2000, x0 [r km, v km/s, m kg], lambda0
[lambda_r kg/km, lambda_v kg s/km, lambda_m]}], m_f_kg, switch_times_mjd2000, and bodies (the
definition's own bodies, name -> body definition, only when it has them: a record must name
every body it was solved with, so a checker in another process can register them; chain
records carry the whole problem_definition instead, multileg.solution_record).
Costates are those of the cost J = (T/(Isp g0)) int u dt in kg, so that
rho = 1 - (Isp g0 [km/s]) |lambda_v| / m - lambda_m is dimensionless. Full double precision
(json writes repr of floats): the transfer is sensitive (9 digits miss Mars by ~120 km).
"""
from __future__ import annotations

import json
import os

import numpy as np

from orbit_opt.constants import DAY_S
from orbit_opt.interplanetary.leg_route import LegSolution
from orbit_opt.interplanetary.problem import InterplanetaryProblem
from orbit_opt.solutions import SOLUTIONS_DIR


def solution_record(problem: InterplanetaryProblem, t0_mjd2000: float, tof_days: float,
                    sol: LegSolution, extra: dict | None = None) -> dict:
    """The stored-solution record of one departure -> rendezvous leg (the module's format).

    Parameters
    ----------
    problem : InterplanetaryProblem
        The single-leg problem.
    t0_mjd2000 : float
        Departure epoch [MJD2000, TDB].
    tof_days : float
        Time of flight [d].
    sol : LegSolution
        The leg's solution at (t0, TOF).
    extra : dict, optional
        More keys, added last.

    Returns
    -------
    dict
        The record: nodes (the departure with its v_inf direction), one leg with x0 [km, km/s,
        kg] and lambda0 [kg/km, kg s/km, -], m_f_kg, switch_times_mjd2000, residual_norm;
        bodies (the problem's own bodies' definitions) when it has any.
    """
    sc = problem.spacecraft
    t1 = t0_mjd2000 + tof_days
    dep, arr = problem.nodes[0], problem.nodes[-1]
    vinf_dir = (sol.x0[3:6] - np.asarray(problem.leg_problem(t0_mjd2000, tof_days).v0_body_km_s))
    rec = {
        "problem": problem.name,
        "dynamics": "two_body_cartesian",
        "frame": "ICRF",
        "ephemeris": "de421",
        "time_scale": "TDB",
        "mu_sun_km3_s2": float(problem.mu_sun_km3_s2),
        "spacecraft": {"m0_kg": sc.m0_kg, "thrust_n": sc.thrust_n, "isp_s": sc.isp_s,
                       "g0_m_s2": sc.g0_m_s2},
        "nodes": [
            {"type": dep.type, "body": dep.body, "t_mjd2000": float(t0_mjd2000),
             "vinf_km_s": float(dep.vinf_km_s),
             "vinf_direction": [float(x) for x in vinf_dir / max(np.linalg.norm(vinf_dir), 1e-300)]},
            {"type": arr.type, "body": arr.body, "t_mjd2000": float(t1), "vinf_km_s": 0.0},
        ],
        "legs": [{"t0_mjd2000": float(t0_mjd2000), "t1_mjd2000": float(t1),
                  "x0": [float(x) for x in sol.x0], "lambda0": [float(x) for x in sol.lambda0],
                  "control": sol.law}],
        "m_f_kg": float(sol.m_f_kg),
        "switch_times_mjd2000": [float(t0_mjd2000 + t / DAY_S) for t in sol.switch_times_s],
        "residual_norm": float(sol.residual_norm),
    }
    if problem.bodies is not None:
        rec["bodies"] = problem.to_dict()["bodies"]
    if extra:
        rec.update(extra)
    return rec


def save(record: dict, directory: str = SOLUTIONS_DIR) -> str:
    """Write a record as <directory>/<problem>.json (indented, full precision).

    Parameters
    ----------
    record : dict
        The record (with "problem").
    directory : str, optional
        Target folder (created if missing); default SOLUTIONS_DIR.

    Returns
    -------
    str
        The path written.
    """
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, record["problem"] + ".json")
    with open(path, "w") as fh:
        json.dump(record, fh, indent=2)
        fh.write("\n")
    return path


def load(name: str, directory: str = SOLUTIONS_DIR) -> dict:
    """A stored record by problem name.

    Parameters
    ----------
    name : str
        The problem's name (the file name stem).
    directory : str, optional
        The folder; default SOLUTIONS_DIR.

    Returns
    -------
    dict
        The record.
    """
    with open(os.path.join(directory, name + ".json")) as fh:
        return json.load(fh)
