"""Paper 000's stored-solution records: chi by PARAMETER_NAMES, x7f, t_f, arcs, residuals
(orbit_opt/solutions/<problem>.json, extra local optima <problem>.<k>.json)."""
from __future__ import annotations

import json
import os

import numpy as np

from orbit_opt.equinoctial.cost import Evaluation
from orbit_opt.equinoctial.problem import PARAMETER_NAMES
from orbit_opt.solutions import SOLUTIONS_DIR


def solution_record(problem_name: str, chi, e: Evaluation, residual_names, tol: float,
                    extra: dict | None = None) -> dict:
    """Paper 000's stored-solution record of chi.

    Parameters
    ----------
    problem_name : str
        The problem's name (the file name stem).
    chi : array (8,)
        The parametric vector, in PARAMETER_NAMES order.
    e : Evaluation
        Its evaluation (x7f, tf_s, J_mod, residuals, H_f, lambda7_f, arcs).
    residual_names : list of str
        Names of e.residuals (TransferEvaluator.residual_names).
    tol : float
        The integration tolerance of e.
    extra : dict, optional
        More keys, added last (they may override).

    Returns
    -------
    dict
        The record: parameters by name, x7f, tf_s [s], J_mod, powered_arcs, residuals by name,
        H_f, lambda7_f, arcs (powered, t_start_s, t_end_s), integration_tolerance.
    """
    rec = {
        "problem": problem_name,
        "parameters": {n: float(v) for n, v in zip(PARAMETER_NAMES, chi)},
        "x7f": float(e.x7f),
        "tf_s": float(e.tf_s),
        "J_mod": float(e.j_mod),
        "powered_arcs": int(e.powered_arcs),
        "residuals": {n: float(v) for n, v in zip(residual_names, e.residuals)},
        "H_f": float(e.h_f),
        "lambda7_f": float(e.lambda7_f),
        "arcs": [{"powered": bool(p), "t_start_s": float(a), "t_end_s": float(b)}
                 for p, a, b in e.arcs],
        "integration_tolerance": tol,
    }
    if extra:
        rec.update(extra)
    return rec

def chi_of(record: dict) -> np.ndarray:
    """chi of a stored record, in PARAMETER_NAMES order.

    Parameters
    ----------
    record : dict
        A record with "parameters" (solution_record's format).

    Returns
    -------
    array (8,)
        The parametric vector.
    """
    return np.array([record["parameters"][n] for n in PARAMETER_NAMES], float)

def save(record: dict, k: int = 0, directory: str = SOLUTIONS_DIR) -> str:
    """Write a record as <problem>.json (k = 0) or <problem>.<k>.json (indented, sorted keys).

    Parameters
    ----------
    record : dict
        The record (solution_record's format, with "problem").
    k : int, optional
        0: the main solution; k > 0: extra local optimum k.
    directory : str, optional
        Target folder (created if missing); default SOLUTIONS_DIR.

    Returns
    -------
    str
        The path written, <directory>/<problem>[.<k>].json.
    """
    os.makedirs(directory, exist_ok=True)
    name = record["problem"] + (f".{k}" if k else "") + ".json"
    path = os.path.join(directory, name)
    with open(path, "w") as fh:
        json.dump(record, fh, indent=2, sort_keys=True)
        fh.write("\n")
    return path

def save_as_main(record: dict, directory: str = SOLUTIONS_DIR) -> str:
    """Store record as <problem>.json; an existing main solution moves to the next free
    <problem>.<k>.json, so nothing stored is lost.

    Parameters
    ----------
    record : dict
        The record (solution_record's format, with "problem").
    directory : str, optional
        Target folder; default SOLUTIONS_DIR.

    Returns
    -------
    str
        The path of the new main file.
    """
    main = os.path.join(directory, record["problem"] + ".json")
    if os.path.exists(main):
        k = 1
        while os.path.exists(os.path.join(directory, f"{record['problem']}.{k}.json")):
            k += 1
        os.replace(main, os.path.join(directory, f"{record['problem']}.{k}.json"))
    return save(record, 0, directory)
