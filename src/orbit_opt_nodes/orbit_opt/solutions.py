"""Stored converged solutions: solutions/<problem>.json (extra local optima <problem>.<k>.json)."""
from __future__ import annotations

import glob
import json
import os

import numpy as np

from .cost import Evaluation
from .problems import PARAMETER_NAMES

SOLUTIONS_DIR = os.path.join(os.path.dirname(__file__), "solutions")


def solution_record(problem_name: str, chi, e: Evaluation, residual_names, tol: float,
                    extra: dict | None = None) -> dict:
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
    return np.array([record["parameters"][n] for n in PARAMETER_NAMES], float)


def save(record: dict, k: int = 0, directory: str = SOLUTIONS_DIR) -> str:
    os.makedirs(directory, exist_ok=True)
    name = record["problem"] + (f".{k}" if k else "") + ".json"
    path = os.path.join(directory, name)
    with open(path, "w") as fh:
        json.dump(record, fh, indent=2, sort_keys=True)
        fh.write("\n")
    return path


def save_as_main(record: dict, directory: str = SOLUTIONS_DIR) -> str:
    """Store record as <problem>.json; an existing main solution moves to the next free
    <problem>.<k>.json, so nothing stored is lost."""
    main = os.path.join(directory, record["problem"] + ".json")
    if os.path.exists(main):
        k = 1
        while os.path.exists(os.path.join(directory, f"{record['problem']}.{k}.json")):
            k += 1
        os.replace(main, os.path.join(directory, f"{record['problem']}.{k}.json"))
    return save(record, 0, directory)


def load_all(directory: str = SOLUTIONS_DIR) -> list[dict]:
    out = []
    for path in sorted(glob.glob(os.path.join(directory, "*.json"))):
        with open(path) as fh:
            rec = json.load(fh)
        rec["_file"] = os.path.basename(path)
        out.append(rec)
    return out


def stored(problem_name: str, k: int = 0, directory: str = SOLUTIONS_DIR) -> dict:
    """A stored solution of a problem: the main one (<problem>.json) or extra k."""
    name = problem_name + (f".{k}" if k else "") + ".json"
    for rec in load_all(directory):
        if rec["_file"] == name:
            return rec
    raise KeyError(f"no stored solution {name!r}")
