"""What a solving strategy may ask of the pipeline, and what it hands back.

A strategy (one per `Problem.method`) is ROS-free core code. It talks to the pipeline only
through `Pipeline`: rows to evaluate on the evaluators (`evaluate`), independent jobs for the
evaluators' refine services (`jobs`), the refiner node's final polish (`refine_final`), DE
generations and stage progress to publish (`generation`, `progress`), and the cancel flag.
The DE manager implements `Pipeline` over ROS services and topics; `LocalPipeline` runs the
same strategy in one process (tests, benches), so both give the same numbers.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from orbit_opt import registry


class Cancelled(Exception):
    """The run was cancelled while a strategy waited on the pipeline."""

@dataclass
class Outcome:
    """What a strategy hands back: the result of one solve.

    Parameters
    ----------
    status : str
        "converged" | "not_converged" | "cancelled".
    method : str
        The strategy that produced it ("ihm", "continuation", "multistep", ...).
    chi : array (n,) or None, optional
        The result's parametric vector, in the problem's chi order.
    evaluation : object or None, optional
        Paper 000: the equinoctial.cost.Evaluation of chi at the refinement tolerance.
    trajectory : object or None, optional
        Paper 000: the sampled trajectory (equinoctial.trajectory.Samples).
    evaluations : int, optional
        Rows evaluated.
    generations : int, optional
        DE generations run.
    note : str, optional
        Why not converged, or how it converged.
    residual_names : list of str, optional
        Names of the evaluation's residuals.
    record : dict or None, optional
        Paper 001: the stored-solution record of the result (checked).
    """
    status: str                        # "converged" | "not_converged" | "cancelled"
    method: str                        # the strategy that produced it
    chi: np.ndarray | None = None
    evaluation: object | None = None   # cost.Evaluation at the refinement tolerance
    trajectory: object | None = None   # trajectory.Samples
    evaluations: int = 0
    generations: int = 0
    note: str = ""                     # why not converged, or how it converged
    residual_names: list = field(default_factory=list)
    record: dict | None = None         # paper 001: the stored-solution keys of the result

class Pipeline(Protocol):
    """What a strategy may ask of the pipeline (the DE manager over ROS, or LocalPipeline)."""
    def evaluate(self, kind: str, rows: np.ndarray, generation: int = 0) -> np.ndarray:
        """Rows of a kind in registry.ROW_KINDS -> (n, k) outputs; each row independent.

        Parameters
        ----------
        kind : str
            The row kind.
        rows : array (n, m)
            The rows, in the kind's column order.
        generation : int, optional
            The DE generation they belong to (for progress reporting).

        Returns
        -------
        array (n, k)
            The kind's outputs per row.
        """

    def jobs(self, kind: str, payloads: list, accept: Callable | None = None) -> list:
        """Jobs of a kind in registry.JOB_KINDS, run in parallel; results in order. With accept,
        the jobs after the first accepted result in list order are dropped (None), the same
        whatever the number of evaluators.

        Parameters
        ----------
        kind : str
            The job kind.
        payloads : list of array
            One parameter vector per job.
        accept : callable, optional
            accept(JobResult) -> bool.

        Returns
        -------
        list of JobResult or None
            One per payload, in order (None: dropped).
        """

    def refine_final(self, chi) -> np.ndarray | None:
        """The refiner node's polish of chi (None: no refiner, polish locally).

        Parameters
        ----------
        chi : array (8,)
            Paper 000's parametric vector.

        Returns
        -------
        array (8,) or None
            The polished chi.
        """

    def generation(self, restart: int, gen) -> None:
        """A DE generation (de.Generation) to publish.

        Parameters
        ----------
        restart : int
            The DE restart it belongs to.
        gen : Generation
            The generation.
        """

    def progress(self, stage: str, index: int, values: dict, note: str = "", job: int = 0) -> None:
        """A stage's progress to publish.

        Parameters
        ----------
        stage : str
            The stage's name (e.g. "multistart", "candidate").
        index : int
            Its counter.
        values : dict
            Named float values.
        note : str, optional
            Plain-words detail.
        job : int, optional
            The job it comes from (0: the strategy itself).
        """
        ...

    def state(self, state: str) -> None:
        """Run state for status queries: running | refining | ...

        Parameters
        ----------
        state : str
            The new state.
        """

    def cancelled(self) -> bool:
        """Whether the run has been cancelled (the strategy then raises Cancelled).

        Returns
        -------
        bool
        """
        ...

    def log(self, msg: str) -> None:
        """A log line.

        Parameters
        ----------
        msg : str
            The message.
        """
        ...

class LocalPipeline:
    """Everything in this process: rows and jobs through registry.rows / registry.job.

    Parameters
    ----------
    problem : Problem | TwoBodyProblem | CR3BPProblem
        The problem the rows and jobs belong to.
    on_generation : callable, optional
        on_generation(restart, Generation) for each DE generation.
    on_progress : callable, optional
        on_progress(stage, index, values, note, job) for each progress item.
    should_stop : callable, optional
        should_stop() -> bool, the cancel flag.
    log : callable, optional
        log(message).
    """

    def __init__(self, problem, on_generation: Callable | None = None,
                 on_progress: Callable | None = None, should_stop: Callable | None = None,
                 log: Callable | None = None):
        self._work = registry
        self.problem = problem
        self._on_gen = on_generation or (lambda restart, gen: None)
        self._on_progress = on_progress or (lambda *a, **k: None)
        self._stop = should_stop or (lambda: False)
        self._log = log or (lambda msg: None)
        self.progress_log: list = []

    def evaluate(self, kind, rows, generation=0):
        """registry.rows(kind, problem, rows) in this process (generation is ignored);
        Parameters and Returns as in Pipeline.evaluate.
        """
        return self._work.rows(kind, self.problem, np.asarray(rows, float))

    def jobs(self, kind, payloads, accept=None):
        """registry.job for each payload in order, stopping after the first accepted result;
        Parameters as in Pipeline.jobs.

        Returns
        -------
        list of JobResult or None
            One per payload (None after the first accepted one).
        """
        out = []
        for k, p in enumerate(payloads):
            cb = (lambda stage, i, values, note="", _k=k: self.progress(stage, i, values, note, _k))
            out.append(self._work.job(kind, self.problem, np.asarray(p, float), cb))
            if accept is not None and accept(out[-1]):
                break
        return out + [None] * (len(payloads) - len(out))

    def refine_final(self, chi):
        """No refiner node here: always None, chi ignored (the strategy polishes locally;
        Pipeline.refine_final)."""
        return None

    def generation(self, restart, gen):
        """Pass a DE generation to on_generation(restart, gen) (Pipeline.generation)."""
        self._on_gen(restart, gen)

    def progress(self, stage, index, values, note="", job=0):
        """Record (stage, job, index, values, note) in progress_log and pass it to on_progress
        (Pipeline.progress).
        """
        self.progress_log.append((stage, job, index, dict(values), note))
        self._on_progress(stage, index, values, note, job)

    def state(self, state):
        """Ignored here (Pipeline.state)."""
        pass

    def cancelled(self):
        """should_stop() (Pipeline.cancelled)."""
        return self._stop()

    def log(self, msg):
        """Pass a log line to log(msg) (Pipeline.log)."""
        self._log(msg)
