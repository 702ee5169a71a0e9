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
    def evaluate(self, kind: str, rows: np.ndarray, generation: int = 0) -> np.ndarray:
        """Rows of a kind in registry.ROW_KINDS -> (n, k) outputs; each row independent."""

    def jobs(self, kind: str, payloads: list, accept: Callable | None = None) -> list:
        """Jobs of a kind in registry.JOB_KINDS, run in parallel; results in order. With accept,
        the jobs after the first accepted result in list order are dropped (None), the same
        whatever the number of evaluators."""

    def refine_final(self, chi) -> np.ndarray | None:
        """The refiner node's polish of chi (None: no refiner, polish locally)."""

    def generation(self, restart: int, gen) -> None:
        """A DE generation (de.Generation) to publish."""

    def progress(self, stage: str, index: int, values: dict, note: str = "", job: int = 0) -> None:
        ...

    def state(self, state: str) -> None:
        """Run state for status queries: running | refining | ..."""

    def cancelled(self) -> bool:
        ...

    def log(self, msg: str) -> None:
        ...

class LocalPipeline:
    """Everything in this process: rows and jobs through registry.rows / registry.job."""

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
        return self._work.rows(kind, self.problem, np.asarray(rows, float))

    def jobs(self, kind, payloads, accept=None):
        out = []
        for k, p in enumerate(payloads):
            cb = (lambda stage, i, values, note="", _k=k: self.progress(stage, i, values, note, _k))
            out.append(self._work.job(kind, self.problem, np.asarray(p, float), cb))
            if accept is not None and accept(out[-1]):
                break
        return out + [None] * (len(payloads) - len(out))

    def refine_final(self, chi):
        return None

    def generation(self, restart, gen):
        self._on_gen(restart, gen)

    def progress(self, stage, index, values, note="", job=0):
        self.progress_log.append((stage, job, index, dict(values), note))
        self._on_progress(stage, index, values, note, job)

    def state(self, state):
        pass

    def cancelled(self):
        return self._stop()

    def log(self, msg):
        self._log(msg)
