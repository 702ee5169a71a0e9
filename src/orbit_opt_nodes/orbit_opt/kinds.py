"""The units of work a dynamics gives the evaluators, and what multistep needs of it.

A row kind maps each row of a batch to a fixed number of outputs, each row on its own (so a
batch's result is the same however it is split over evaluators). A job kind is a longer task
(a polish, a family trace, a paper 001 route) sent whole to one evaluator's refine service.
Each dynamics package lists its kinds in its `work` module; `orbit_opt.registry` looks them
up by name, so an evaluator node only forwards the kind it was given.
"""
from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass
class RowResult:
    """What a row kind returns for a batch.

    Parameters
    ----------
    values : array (n, k)
        The k outputs of each of the n rows (their meaning is the kind's, e.g. J_mod, or
        [energy m_f kg, converged 0/1, ...] for a multistep row kind).
    status : array (n,) of int
        The propagation Status code of each row for j_mod rows, 0 otherwise.
    residuals : array (n, r) or None, optional
        The residual vector of each row, for kinds that have one (j_mod).
    """
    values: np.ndarray                 # (n, k)
    status: np.ndarray                 # (n,) int, propagation Status for j_mod rows, 0 otherwise
    residuals: np.ndarray | None = None


@dataclass
class JobResult:
    """What a job kind returns: a chi with its evaluation, if any, and named outputs (e.g. a
    family's summary).

    Parameters
    ----------
    chi : array (n,) or None
        The job's resulting parametric vector, in the problem's chi order; None: none found.
    evaluation : object or None
        Paper 000: the equinoctial.cost.Evaluation of chi; None otherwise.
    values : dict, optional
        Named float outputs (e.g. "free_time", "bang_bang": 1.0 when reached).
    note : str, optional
        How the job ended, in plain words.
    record : dict or None, optional
        Paper 001 problems: the stored-solution record of the result (the dynamics' store
        format), for the independent check.
    """
    chi: np.ndarray | None
    evaluation: object | None          # equinoctial.cost.Evaluation
    values: dict = field(default_factory=dict)
    note: str = ""
    record: dict | None = None         # a stored-solution record (paper 001 problems)


@dataclass(frozen=True)
class RowKind:
    """A row kind of one dynamics: its output columns (a number, or a function of the
    problem) and function(problem, rows) -> RowResult.

    Parameters
    ----------
    dynamics : str
        The dynamics name whose problems the kind accepts.
    columns : int or callable
        Input columns per row, or columns(problem) -> int.
    run : callable
        run(problem, rows (n, columns)) -> RowResult.
    """
    dynamics: str
    columns: object
    run: Callable


@dataclass(frozen=True)
class JobKind:
    """A job kind of one dynamics: the parameters it expects (a number, or a function of the
    problem) and function(problem, params, on_progress) -> JobResult.

    Parameters
    ----------
    dynamics : str
        The dynamics name whose problems the kind accepts.
    parameters : int or callable
        Length of the parameter vector, or parameters(problem) -> int.
    run : callable
        run(problem, params (n,), on_progress) -> JobResult.
    """
    dynamics: str
    parameters: object
    run: Callable


@dataclass(frozen=True)
class Route:
    """What multistep needs of a dynamics: its row and job kinds, the chi box and names, the
    independent record check, and the warm-start columns (0: rows are chi only; w: rows are
    chi + w warm values taken from outputs [2:2+w] of the nearest solved row, and a
    candidate's job gets chi + its own row's outputs [2:2+w]). Row outputs start with
    [energy m_f kg, converged 0/1].

    Parameters
    ----------
    row_kind : str
        The row kind of the global stage (a key of registry.ROW_KINDS).
    job_kind : str
        The job kind of a candidate's route (a key of registry.JOB_KINDS).
    bounds : callable
        bounds(problem) -> (lower, upper) of chi, in chi_names order.
    chi_names : callable
        chi_names(problem) -> list of str.
    check : callable
        check(record) -> list of reasons the record does not re-propagate ([] = accepted).
    warm : int, optional
        Warm values per solved row (0: none).
    warm_rows : int, optional
        Warm starts per row, from the warm_rows nearest solved rows.
    costs : callable or None, optional
        costs(problem, outputs (n, k)) -> DE costs (n,); None: -outputs[:, 0] for converged rows.
    restarts : bool, optional
        Whether the DE may restart from another seed (up to search.restarts times) while no
        candidate's route converges.
    periods : callable or None, optional
        periods(problem) -> per chi component the period of a phase whose bounds span it
        (chi and chi + period are one transfer), NaN elsewhere; None: no phase.
    """
    row_kind: str
    job_kind: str
    bounds: Callable        # problem -> (lower, upper)
    chi_names: Callable     # problem -> [str]
    check: Callable         # record -> [reason] ([] = accepted)
    warm: int = 0
    warm_rows: int = 1      # warm starts per row: from the warm_rows nearest solved rows
    costs: Callable | None = None   # (problem, outputs) -> DE costs; default -out[:, 0]
    # when no candidate's route converges, the DE starts again from another seed, up to
    # search.restarts times (False: never; the dynamics' search settings have no restarts)
    restarts: bool = False
    periods: Callable | None = None   # problem -> period per chi component (NaN: none)


class ProblemCache:
    """factory(problem) per problem, least recently used out (building one compiles).

    Parameters
    ----------
    factory : callable
        factory(problem) -> the object to cache (e.g. an evaluator with compiled integrators).
    size : int, optional
        Problems kept (default 8).
    """

    def __init__(self, factory: Callable, size: int = 8):
        self.factory, self.size, self.items = factory, size, OrderedDict()

    def get(self, problem):
        """The cached object for `problem`, built on first use.

        Parameters
        ----------
        problem : object
            A problem with to_json(); its SHA-256 is the key, so equal problems share an entry.

        Returns
        -------
        object
            factory(problem), built now or earlier.
        """
        key = hashlib.sha256(problem.to_json().encode()).hexdigest()
        obj = self.items.get(key)
        if obj is None:
            obj = self.items[key] = self.factory(problem)
            while len(self.items) > self.size:
                self.items.popitem(last=False)
        self.items.move_to_end(key)
        return obj
