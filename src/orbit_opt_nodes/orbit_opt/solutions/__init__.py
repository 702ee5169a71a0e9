"""Stored converged solutions of every dynamics, as JSON files in this folder:
<problem>.json, and extra local optima <problem>.<k>.json. Each record carries its
"dynamics" key (none: paper 000's "mee"); its format is its package's `store` module's
(equinoctial.store, interplanetary.store, cr3bp.store)."""
from __future__ import annotations

import glob
import json
import os

SOLUTIONS_DIR = os.path.dirname(os.path.abspath(__file__))



def load_all(directory: str = SOLUTIONS_DIR) -> list[dict]:
    """Every stored solution record in a folder, sorted by file name.

    Parameters
    ----------
    directory : str, optional
        The folder of *.json records; default SOLUTIONS_DIR (this package's folder).

    Returns
    -------
    list of dict
        The records as parsed JSON, each with an added "_file" key (its base name, e.g.
        "paper000-global.json").
    """
    out = []
    for path in sorted(glob.glob(os.path.join(directory, "*.json"))):
        with open(path) as fh:
            rec = json.load(fh)
        rec["_file"] = os.path.basename(path)
        out.append(rec)
    return out



def stored(problem_name: str, k: int = 0, directory: str = SOLUTIONS_DIR) -> dict:
    """A stored solution of a problem: the main one (<problem>.json) or extra k.

    Parameters
    ----------
    problem_name : str
        The problem's name (e.g. "paper000-global").
    k : int, optional
        0 (default): the main record <problem>.json; k > 0: the extra local optimum
        <problem>.<k>.json.
    directory : str, optional
        The folder of records; default SOLUTIONS_DIR.

    Returns
    -------
    dict
        The record (load_all's, with "_file").

    Raises
    ------
    KeyError
        When there is no such file.
    """
    name = problem_name + (f".{k}" if k else "") + ".json"
    for rec in load_all(directory):
        if rec["_file"] == name:
            return rec
    raise KeyError(f"no stored solution {name!r}")
