"""method=ihm: paper 000's indirect heuristic method as a strategy.

DE/best/1/exp over chi with J_mod evaluated on the evaluators (row kind j_mod), polishing of
distinct candidates as jobs on the evaluators (job kind polish), an archive of verified
extremals, and the refiner node's final polish of the best
(orbit_opt.equinoctial.campaign.Campaign).
"""
from __future__ import annotations

import numpy as np

from orbit_opt.equinoctial.campaign import Campaign
from orbit_opt.equinoctial.problem import Problem
from orbit_opt.equinoctial.refine import Refiner, RefineResult
from orbit_opt.equinoctial.trajectory import sample
from orbit_opt.equinoctial.work import final_evaluator
from orbit_opt.strategies.base import Cancelled, Outcome, Pipeline


class IHMStrategy:
    """method=ihm: paper 000's DE/best/1/exp with polishing jobs and a final polish.

    Parameters
    ----------
    problem : Problem
        Paper 000's problem (its de and refinement settings).
    """
    name = "ihm"

    def __init__(self, problem: Problem):
        self.problem = problem

    def run(self, pipe: Pipeline) -> Outcome:
        """Run the campaign on the pipeline: J_mod rows, polish jobs (each re-evaluated here), then
        the refiner's final polish of the best when its J_mod is below
        refinement.max_candidate_j_mod.

        Parameters
        ----------
        pipe : Pipeline
            The pipeline (row kind j_mod, job kind polish).

        Returns
        -------
        Outcome
            "converged" when an extremal (J_mod <= refinement.accept_j_mod) was archived, else
            the best point with a note.

        Raises
        ------
        Cancelled
            When the pipeline's cancel flag is set.
        """
        p = self.problem
        gen_no = {"g": 0}

        def batch(rows):
            return pipe.evaluate("j_mod", rows, generation=gen_no["g"])[:, 0]

        def on_generation(restart, gen):
            gen_no["g"] = gen.index + 1
            pipe.generation(restart, gen)

        def checked(r):
            # a polished chi is evaluated again here: an evaluator's reported J_mod is never
            # what enters the archive (one shoot, against a polish of many)
            if r is None or r.chi is None:
                return None
            return RefineResult(np.asarray(r.chi, float), final_evaluator(p).evaluate(r.chi))

        def refine_many(chis, accept=None):
            pipe.state("refining")
            ok = None if accept is None else (lambda r: r.chi is not None and accept(checked(r)))
            try:
                return [checked(r) for r in pipe.jobs("polish", chis, accept=ok)]
            finally:
                pipe.state("running")

        campaign = Campaign(p, batch=batch, refine_many=refine_many, on_generation=on_generation,
                            should_stop=pipe.cancelled, log=pipe.log)
        res = campaign.run()
        if res.status == "cancelled":
            raise Cancelled()
        ev = campaign.final_ev
        # the final polish, as every other, only where an extremal can be near
        if p.refinement.enabled and res.chi is not None and \
                res.evaluation.j_mod < p.refinement.max_candidate_j_mod:
            pipe.state("refining")
            chi = pipe.refine_final(res.chi)
            polished = (Refiner(p).refine(res.chi) if chi is None
                        else RefineResult(np.asarray(chi, float), ev.evaluate(chi)))
            if pipe.cancelled():
                raise Cancelled()
            if polished.evaluation.j_mod < res.evaluation.j_mod:
                res.chi, res.evaluation = polished.chi, polished.evaluation
                if res.status == "not_converged" and res.archive.add(polished.chi, polished.evaluation):
                    res.status = "converged"
        if res.chi is None:
            return Outcome("not_converged", self.name, evaluations=res.evaluations,
                           generations=res.generations, note="no finite candidate",
                           residual_names=ev.residual_names)
        note = "" if res.status == "converged" else (
            f"no extremal with J_mod <= {campaign.tolerance:.0e} found; best J_mod "
            f"{res.evaluation.j_mod:.3e} returned (DE: {res.generations} generations, best "
            f"J_mod {min((h[2] for h in res.history), default=float('nan')):.3e}; polished "
            f"{sum(campaign.polished_counts)} candidates with J_mod < "
            f"{campaign.max_candidate_j_mod:g}"
            + ("; the all-coast plateau is J_mod 0.827" if not sum(campaign.polished_counts) else "")
            + ")")
        return Outcome("converged" if res.status == "converged" else "not_converged", self.name,
                       res.chi, res.evaluation, sample(ev, res.chi), res.evaluations,
                       res.generations, note, ev.residual_names)
