"""Solving strategies, one per `Problem.method`, run by the DE manager through `Pipeline`.

  ihm           paper 000: DE/best/1/exp + refinement (strategies.ihm)
  continuation  min-time multistart -> min-fuel family -> free-time solve
                (strategies.continuation)
  multistep     paper 001 (two-body and CR3BP problems): DE over chi with the energy-optimal
                m_f, then energy -> continuation -> bang-bang -> NLP (strategies.multistep)
  auto          MEE problems: continuation first; if it finds no verified extremal, the DE
                route with the request's DE budget. Continuation is first because it is the
                route that found the best extremals we know (global window x7f 0.19447 in
                ~35 s against the DE route's 0.19266 in ~6 min) and it ends quickly, with a
                reason, where it fails.
"""
from __future__ import annotations

from orbit_opt.equinoctial.problem import Problem
from orbit_opt.kinds import JobResult
from orbit_opt.registry import ROUTES as _ROUTES
from orbit_opt.registry import dynamics_of
from orbit_opt.strategies.base import Cancelled, LocalPipeline, Outcome, Pipeline
from orbit_opt.strategies.continuation import ContinuationStrategy
from orbit_opt.strategies.ihm import IHMStrategy
from orbit_opt.strategies.multistep import MultiStepStrategy

MULTISTEP_DYNAMICS = tuple(_ROUTES)


class AutoStrategy:
    """method=auto for MEE problems: continuation first, then the DE route if it finds no
    verified extremal.

    Parameters
    ----------
    problem : Problem
        Paper 000's problem.
    """
    name = "auto"

    def __init__(self, problem: Problem):
        self.problem = problem

    def run(self, pipe: Pipeline) -> Outcome:
        """ContinuationStrategy, then (if not converged) IHMStrategy; the better result, with both
        notes.

        Parameters
        ----------
        pipe : Pipeline
            The pipeline (the row and job kinds of both strategies).

        Returns
        -------
        Outcome
            The continuation's if it converged; else the DE route's, unless neither converged
            and the continuation's J_mod is lower; evaluations of both counted.

        Raises
        ------
        Cancelled
            When the pipeline's cancel flag is set.
        """
        first = ContinuationStrategy(self.problem).run(pipe)
        if first.status == "converged":
            return first
        pipe.log(f"auto: continuation did not converge ({first.note[:200]}); running the DE route")
        second = IHMStrategy(self.problem).run(pipe)
        second.evaluations += first.evaluations
        better = second
        if second.status != "converged" and first.evaluation is not None and (
                second.evaluation is None or first.evaluation.j_mod < second.evaluation.j_mod):
            better = first
        better.note = (f"auto: continuation: {first.note}" if better is first else
                       (f"auto: continuation did not converge, DE route: {second.note}"
                        if second.note else "auto: continuation did not converge; DE route converged"))
        return better


STRATEGIES = {"ihm": IHMStrategy, "continuation": ContinuationStrategy, "auto": AutoStrategy}


def make(problem):
    """The strategy for a problem: multistep for the dynamics in ROUTES (auto and multistep
    alike), else STRATEGIES[problem.method].

    Parameters
    ----------
    problem : Problem | TwoBodyProblem | CR3BPProblem
        The problem.

    Returns
    -------
    object
        A strategy with run(pipe) -> Outcome.
    """
    if dynamics_of(problem) in MULTISTEP_DYNAMICS:
        return MultiStepStrategy(problem)      # auto and multistep alike
    return STRATEGIES[problem.method](problem)


def solve_local(problem: Problem, **pipeline_kw) -> Outcome:
    """Run the problem's strategy in this process (the same numbers as the pipeline).

    Parameters
    ----------
    problem : Problem | TwoBodyProblem | CR3BPProblem
        The problem.
    **pipeline_kw
        LocalPipeline's keywords (on_generation, on_progress, should_stop, log).

    Returns
    -------
    Outcome
        The strategy's result.

    Raises
    ------
    Cancelled
        When should_stop() turns true.
    """
    return make(problem).run(LocalPipeline(problem, **pipeline_kw))


__all__ = ["STRATEGIES", "make", "solve_local", "Outcome", "JobResult", "Pipeline",
           "LocalPipeline", "Cancelled", "AutoStrategy", "ContinuationStrategy", "IHMStrategy",
           "MultiStepStrategy"]
