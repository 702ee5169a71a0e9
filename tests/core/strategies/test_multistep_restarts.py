"""The multistep global stage restarts its DE from a new seed while no candidate's route
converged (Route.restarts; CR3BP), up to search.restarts times, in one process
(strategies.base.LocalPipeline; the jobs replaced by stubs that fail or succeed)."""
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from orbit_opt import catalogue
from orbit_opt.errors import ProblemError
from orbit_opt.strategies import multistep
from orbit_opt.strategies.base import LocalPipeline

TINY = ["search.population=5", "search.generations=0"]


def _run(monkeypatch, converge, restarts):
    """converge: whether the stub jobs return a checked bang-bang record."""
    monkeypatch.setitem(multistep.ROUTES, "cr3bp",
                        replace(multistep.ROUTES["cr3bp"], check=lambda rec: []))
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
    jobs = []

    def run_jobs(kind, payloads, accept=None):
        jobs.append(len(payloads))
        if not converge:
            return [None] * len(payloads)
        return [SimpleNamespace(chi=np.asarray(q[:3]), note="stub", values={"bang_bang": 1.0},
                                record={"m_f_kg": 990.0 + i}) for i, q in enumerate(payloads)]
    pipe.jobs = run_jobs
    out = multistep.MultiStepStrategy(p).run(pipe)
    return out, seen, rows, jobs


def test_restarts_run_new_seeds_until_the_budget(monkeypatch):
    out, seen, rows, jobs = _run(monkeypatch, False, 2)
    assert [k for k, _ in seen] == [0, 1, 2]
    assert out.status == "not_converged"
    # every round's candidates were tried before the next restart
    assert len(jobs) == 3 and all(n >= 1 for n in jobs)
    assert out.evaluations == 15 and sum(len(r) for r in rows) == 15
    # each restart draws another population
    assert not np.allclose(seen[0][1], seen[1][1]) and not np.allclose(seen[1][1], seen[2][1])
    assert "DE restart 1" in out.note and "DE restart 2" in out.note


def test_no_restart_once_a_candidates_route_converged(monkeypatch):
    out, seen, _, jobs = _run(monkeypatch, True, 2)
    assert [k for k, _ in seen] == [0] and out.evaluations == 5 and len(jobs) == 1
    assert out.status == "converged" and "DE restart" not in out.note
    assert out.record["m_f_kg"] == 990.0 + jobs[0] - 1            # the best checked record


def test_restart_zero_keeps_the_problem_seed_and_restarts_are_validated():
    assert multistep.restart_seed(7, 0) == 7
    assert multistep.restart_seed(7, 1) != multistep.restart_seed(7, 2)
    routes = multistep.ROUTES
    assert routes["cr3bp"].restarts and not routes["two_body_cartesian"].restarts
    with pytest.raises(ProblemError, match="search.restarts"):
        catalogue.builtin("paper001-l1halo-l2halo").with_overrides(["search.restarts=-1"])


def test_not_converged_carries_the_best_point_it_found(monkeypatch):
    """Routes that stopped at a smoothed law (e.g. the NLP's budget ran out) give no
    converged result, but the not_converged one carries the best of them, never no point."""
    p = catalogue.builtin("paper001-l1halo-l2halo").with_overrides(TINY + ["search.candidates=2"])
    pipe = LocalPipeline(p)
    smoothed = [SimpleNamespace(chi=np.array([12.0, 0.1, 0.2]) + i, note="NLP budget",
                                values={"bang_bang": 0.0},
                                record={"m_f_kg": 980.0 + i, "legs": [{"control": "fuel_exp"}]})
                for i in range(2)]
    pipe.jobs = lambda kind, payloads, accept=None: smoothed[:len(payloads)]
    out = multistep.MultiStepStrategy(p).run(pipe)
    assert out.status == "not_converged"
    assert out.record["m_f_kg"] == 981.0 and list(out.chi) == list(smoothed[1].chi)
    assert "best point: m_f 981.0000 kg, law fuel_exp" in out.note


def test_an_internal_error_inside_a_job_is_not_the_requests_fault(monkeypatch):
    """A numerical failure inside a route (here: a ValueError) ends that job without a point
    and says why; the request is not refused (registry.job)."""
    from orbit_opt import registry

    def broken(problem, params, on_progress):
        raise ValueError("the first element of the time grid must match the current time")
    kind = registry.JOB_KINDS["cr3bp_route"]
    monkeypatch.setitem(registry.JOB_KINDS, "cr3bp_route", replace(kind, run=broken))
    p = catalogue.builtin("paper001-l1halo-l2halo")
    n = kind.parameters(p) if callable(kind.parameters) else kind.parameters
    r = registry.job("cr3bp_route", p, np.full(n, 0.5))
    assert r.chi is None and r.record is None
    assert r.note.startswith("internal error in job 'cr3bp_route': ValueError: the first")
    with pytest.raises(ProblemError, match="parameters"):      # the request's own fault
        registry.job("cr3bp_route", p, np.full(n + 1, 0.5))
