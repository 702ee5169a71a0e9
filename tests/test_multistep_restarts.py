"""The multistep global stage restarts its DE from a new seed while the final population holds
no row worth a job (Route.ready; CR3BP: no flyable row), up to search.restarts times, in one
process (strategies.base.LocalPipeline, jobs skipped)."""
from dataclasses import replace

import numpy as np
import pytest

from orbit_opt import catalogue
from orbit_opt.problems import ProblemError
from orbit_opt.strategies import multistep
from orbit_opt.strategies.base import LocalPipeline

TINY = ["search.population=5", "search.generations=0"]


def _run(monkeypatch, ready, restarts):
    monkeypatch.setitem(multistep.ROUTES, "cr3bp",
                        replace(multistep.ROUTES["cr3bp"], ready=ready))
    p = catalogue.builtin("paper001-l1halo-l2halo").with_overrides(
        TINY + [f"search.restarts={restarts}"])
    pipe = LocalPipeline(p)
    seen, rows = [], []
    pipe.generation = lambda restart, gen: seen.append((restart, gen.population.copy()))
    real = pipe.evaluate

    def evaluate(kind, r, generation=0):
        rows.append(np.array(r))
        return real(kind, r, generation)
    pipe.evaluate = evaluate
    pipe.jobs = lambda kind, payloads, accept=None: [None] * len(payloads)
    out = multistep.MultiStepStrategy(p).run(pipe)
    return out, seen, rows


def test_restarts_run_new_seeds_until_the_budget(monkeypatch):
    out, seen, rows = _run(monkeypatch, lambda costs: False, 2)
    assert [k for k, _ in seen] == [0, 1, 2]
    assert out.evaluations == 15 and sum(len(r) for r in rows) == 15
    # each restart draws another population
    assert not np.allclose(seen[0][1], seen[1][1]) and not np.allclose(seen[1][1], seen[2][1])
    assert "DE restart 1" in out.note and "DE restart 2" in out.note


def test_no_restart_when_the_population_is_ready(monkeypatch):
    out, seen, _ = _run(monkeypatch, lambda costs: True, 2)
    assert [k for k, _ in seen] == [0] and out.evaluations == 5
    assert "DE restart" not in out.note


def test_restart_zero_keeps_the_problem_seed_and_restarts_are_validated():
    assert multistep.restart_seed(7, 0) == 7
    assert multistep.restart_seed(7, 1) != multistep.restart_seed(7, 2)
    assert multistep._cr3bp_ready(np.array([-0.5, 1.0])) is False       # unflyable, failed
    assert multistep._cr3bp_ready(np.array([-0.5, -996.2])) is True      # one flyable row
    with pytest.raises(ProblemError, match="search.restarts"):
        catalogue.builtin("paper001-l1halo-l2halo").with_overrides(["search.restarts=-1"])
