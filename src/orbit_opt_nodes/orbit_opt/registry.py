"""Every dynamics the pipeline knows, by its "dynamics" name: how its problems load, its row
and job kinds, and its multistep route.

  "mee"                 paper 000: equinoctial elements + costates (orbit_opt.equinoctial)
  "two_body_cartesian"  paper 001 section 4: interplanetary chains (orbit_opt.interplanetary)
  "cr3bp"               paper 001 section 5: Earth-Moon CR3BP (orbit_opt.cr3bp)

A new dynamics is a package with a `work` module (ROW_KINDS, JOB_KINDS, ROUTE) and a problem
loader, added to the three tables below.
"""
from __future__ import annotations

import json
import logging
import os
from typing import Callable

import numpy as np

from orbit_opt import schema
from orbit_opt.cr3bp import definition as cr3bp_definition
from orbit_opt.cr3bp import work as cr3bp_work
from orbit_opt.cr3bp.request import CR3BP, CR3BPProblem, cr3bp_from_dict
from orbit_opt.equinoctial import work as equinoctial_work
from orbit_opt.equinoctial.problem import MEE, Problem, problem_from_dict
from orbit_opt.errors import ProblemError
from orbit_opt.interplanetary import problem as interplanetary_problem
from orbit_opt.interplanetary import work as interplanetary_work
from orbit_opt.interplanetary.request import TWO_BODY, TwoBodyProblem, two_body_from_dict
from orbit_opt.kinds import JobKind, JobResult, Route, RowKind, RowResult

_log = logging.getLogger(__name__)

LOADERS: dict[str, Callable] = {MEE: problem_from_dict, TWO_BODY: two_body_from_dict,
                                CR3BP: cr3bp_from_dict}
# dynamics whose problems travel as a definition dict (TransferProblem.definition_json)
DEFINITION_DYNAMICS = (TWO_BODY, CR3BP)
ROW_KINDS: dict[str, RowKind] = {**equinoctial_work.ROW_KINDS, **interplanetary_work.ROW_KINDS,
                                 **cr3bp_work.ROW_KINDS}
JOB_KINDS: dict[str, JobKind] = {**equinoctial_work.JOB_KINDS, **interplanetary_work.JOB_KINDS,
                                 **cr3bp_work.JOB_KINDS}
# the dynamics that method=multistep solves, with what it needs of each
ROUTES: dict[str, Route] = {TWO_BODY: interplanetary_work.ROUTE, CR3BP: cr3bp_work.ROUTE}


def dynamics_of(problem) -> str:
    """The dynamics name of a problem: its `dynamics` attribute, or "mee" (paper 000) without one.

    Parameters
    ----------
    problem : Problem | TwoBodyProblem | CR3BPProblem
        A validated problem of any dynamics.

    Returns
    -------
    str
        A key of LOADERS ("mee", "two_body_cartesian" or "cr3bp").
    """
    return getattr(problem, "dynamics", MEE)


def any_problem_from_dict(data: dict):
    """A problem of any dynamics from its dict (the "dynamics" key picks the type; none:
    paper 000's "mee").

    Parameters
    ----------
    data : dict
        The problem as plain data (a problem file or the wire's JSON, already parsed); an
        unknown "dynamics" value is passed to paper 000's loader, which names the field.

    Returns
    -------
    Problem | TwoBodyProblem | CR3BPProblem
        The validated problem.

    Raises
    ------
    ProblemError
        On any invalid field; the message names it.
    """
    if isinstance(data, dict) and data.get("dynamics") == MEE:
        data = {k: v for k, v in data.items() if k != "dynamics"}   # the default, named
    if isinstance(data, dict) and data.get("dynamics", MEE) in LOADERS:
        return LOADERS[data.get("dynamics", MEE)](data)
    return problem_from_dict(data)


def problem_from_text(text: str, fmt: str = "yaml", base_dir: str | None = None):
    """A problem of any dynamics from a problem file's content.

    Parameters
    ----------
    text : str
        The file's content: YAML (which reads JSON too) or JSON.
    fmt : str, optional
        "yaml" or "json".
    base_dir : str, optional
        The directory relative file paths inside the problem (SPK kernels) are taken from:
        the file's own directory; None: this process's current directory (a graph's
        evaluators on other hosts need the kernel at the same absolute path).

    Returns
    -------
    Problem | TwoBodyProblem | CR3BPProblem
        The validated problem (any_problem_from_dict).

    Raises
    ------
    ProblemError
        On text that does not parse, or any invalid field; the message names the field and,
        for YAML, the line it stands on.
    """
    data, line_of = schema.parse_text(text, fmt)
    data = _kernels_from(data, base_dir or os.getcwd())
    try:
        return any_problem_from_dict(data)
    except ProblemError as exc:
        raise schema.with_line(exc, line_of) from None


def load_problem_file(path: str):
    """A problem of any dynamics from a YAML (.yaml/.yml) or JSON file (problem_from_text,
    with relative paths inside it taken from the file's directory).

    Raises
    ------
    ProblemError
        On invalid content, naming the field and the line.
    OSError
        When the file cannot be read.
    """
    with open(path) as fh:
        text = fh.read()
    fmt = "yaml" if path.endswith((".yaml", ".yml")) else "json"
    return problem_from_text(text, fmt, os.path.dirname(os.path.abspath(path)))


def _kernels_from(data, base_dir: str):
    """data with its definition's relative SPK kernel paths made absolute from base_dir (the
    only file paths a problem holds: interplanetary definitions' `bodies.<name>.spk.path`)."""
    if isinstance(data, dict) and isinstance(data.get("definition"), dict):
        return {**data, "definition": interplanetary_problem.resolve_kernel_paths(
            data["definition"], base_dir)}
    return data


def problem_document(problem) -> dict:
    """A problem as the plain data of a problem file (problem_from_text reads it back): its
    dict in field order, tuples as lists, an infinite bound as null.

    Parameters
    ----------
    problem : Problem | TwoBodyProblem | CR3BPProblem
        Any validated problem.

    Returns
    -------
    dict
        JSON- and YAML-safe, "dynamics" first.
    """
    d = json.loads(json.dumps(problem.to_dict()))
    d.pop("dynamics", None)
    if isinstance(d.get("definition"), dict) and d["definition"].get("name") == d["name"]:
        del d["definition"]["name"]          # taken from the problem's name
    return {"dynamics": dynamics_of(problem), **d}


# the problem type of each dynamics, and the module whose DEFINITION types its definition
_TYPES = {MEE: (Problem, None), TWO_BODY: (TwoBodyProblem, interplanetary_problem),
          CR3BP: (CR3BPProblem, cr3bp_definition)}


def json_schema(dynamics: str) -> dict:
    """The JSON Schema of a dynamics' problem files, from the same declarations that
    validate them (paper 001's with the definition section's own schema in place).

    Parameters
    ----------
    dynamics : str
        A key of LOADERS.

    Returns
    -------
    dict
        A JSON Schema (draft 2020-12, as pydantic writes it).
    """
    cls, definition = _TYPES[dynamics]
    out = schema.json_schema(cls)
    props = {k: v for k, v in out["properties"].items() if k != "dynamics"}
    out["properties"] = {"dynamics": {"const": dynamics, "default": dynamics,
                                      "description": "Which dynamics (this file's schema)."},
                         **props}
    if definition is not None:
        inner = schema.json_schema(definition.DEFINITION)
        out.setdefault("$defs", {}).update(inner.pop("$defs", {}))
        if "name" in inner.get("required", ()):      # a file takes it from the problem's name
            inner["required"].remove("name")
            inner["properties"]["name"]["description"] = "absent: the problem's name"
        inner["description"] = out["properties"]["definition"].get("description", "")
        out["properties"]["definition"] = inner
    return out


def derived_values(problem) -> dict:
    """The values a problem's definition leaves out and its dynamics derives from the rest
    (e.g. a halo's phase bounds: one period), by definition key; {} when none are.

    Parameters
    ----------
    problem : Problem | TwoBodyProblem | CR3BPProblem
        A validated problem.

    Returns
    -------
    dict
        Key -> value, in the units of the field it fills.
    """
    _, definition = _TYPES[dynamics_of(problem)]
    fn = getattr(definition, "derived_values", None)
    return fn(problem.definition) if fn is not None else {}


def _kind(table: dict, kind: str, problem, where: str):
    """table[kind], checked to be a kind of the problem's dynamics (errors name `where`)."""
    if kind not in table:
        raise ProblemError(f"{where}: unknown {kind!r}; expected one of {', '.join(table)}")
    k = table[kind]
    if k.dynamics != dynamics_of(problem):
        raise ProblemError(f"{where}: {kind!r} is for {k.dynamics} problems, not "
                           f"{dynamics_of(problem)}")
    return k


def row_columns(kind: str, problem) -> int:
    """The number of columns a row of `kind` has for this problem (the row's input width).

    Parameters
    ----------
    kind : str
        A row kind, a key of ROW_KINDS.
    problem : Problem | TwoBodyProblem | CR3BPProblem
        The problem the rows belong to; its dynamics must be the kind's.

    Returns
    -------
    int
        Columns per row (RowKind.columns, evaluated on the problem if it is a function).

    Raises
    ------
    ProblemError
        For an unknown kind, or a kind of another dynamics than the problem's.
    """
    k = _kind(ROW_KINDS, kind, problem, "batch.kind")
    return k.columns(problem) if callable(k.columns) else k.columns


def rows_full(kind: str, problem, rows: np.ndarray) -> RowResult:
    """Run a batch of rows of `kind` on the problem: every output, status and residual.

    Parameters
    ----------
    kind, problem
        As in `row_columns`.
    rows : array (n, k) or (n * k,)
        The rows, in the kind's column order (k = row_columns(kind, problem)); a flat array is
        reshaped to k columns.

    Returns
    -------
    RowResult
        The kind's outputs for every row, each row computed on its own.

    Raises
    ------
    ProblemError
        For an unknown kind or one of another dynamics.
    """
    n = row_columns(kind, problem)
    rows = np.asarray(rows, float).reshape(-1, n)
    return ROW_KINDS[kind].run(problem, rows)


def rows(kind: str, problem, rows: np.ndarray) -> np.ndarray:
    """Run a batch of rows of `kind` on the problem: only the outputs (rows_full(...).values).

    Parameters and Raises as in `rows_full`.

    Returns
    -------
    array (n, m)
        The kind's m outputs per row.
    """
    return rows_full(kind, problem, rows).values


def job(kind: str, problem, params, on_progress: Callable | None = None) -> JobResult:
    """Run one job of `kind` on the problem (a polish, a family trace, a paper 001 route).

    Parameters
    ----------
    kind : str
        A job kind, a key of JOB_KINDS.
    problem : Problem | TwoBodyProblem | CR3BPProblem
        As in `row_columns`.
    params : array (n,)
        The job's parameters (n = JobKind.parameters, evaluated on the problem if it is a
        function), all finite; for a route job, chi in its chi_names order (plus warm values).
    on_progress : callable, optional
        on_progress(stage, index, values, note="") for each stage the job publishes; default:
        ignored.

    Returns
    -------
    JobResult
        The job's chi, evaluation, named values, note and (paper 001) stored-solution record.

    Raises
    ------
    ProblemError
        For an unknown kind, one of another dynamics, or params of the wrong length or not
        finite. Any other exception inside the job is logged and becomes a JobResult without
        a point, its note naming the error ("internal error in job ...").
    """
    k = _kind(JOB_KINDS, kind, problem, "job")
    n = k.parameters(problem) if callable(k.parameters) else k.parameters
    params = np.asarray(params, float)
    if params.shape != (n,) or not np.all(np.isfinite(params)):
        raise ProblemError(f"parameters: job {kind!r} expects {n} finite values, got "
                           f"{params.size}")
    try:
        return k.run(problem, params, on_progress or (lambda *a, **k: None))
    except ProblemError:
        raise                 # the request's own fault (or a run that ended): the caller's
    except Exception as exc:  # noqa: BLE001 - a numerical failure inside the route is ours
        # never the user's fault: the job ends without a point and says why, and the
        # strategy goes on with its next candidate or route
        _log.exception("job %s failed inside its route", kind)
        return JobResult(None, None, note=f"internal error in job {kind!r}: "
                                          f"{type(exc).__name__}: {exc}")
