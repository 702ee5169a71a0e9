"""A solve campaign: DE restarts -> refinement of each run's best candidates -> archive.

Evaluation goes through `batch` (rows -> J_mod), refinement through `refine`
(chi -> RefineResult), so the same campaign runs in one process or over ROS nodes.
Seeds: restart k uses seed + k, so a campaign is reproducible from the problem alone.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from orbit_opt.equinoctial.archive import Archive
from orbit_opt.equinoctial.cost import J_PENALTY, Evaluation, TransferEvaluator
from orbit_opt.equinoctial.problem import Problem
from orbit_opt.equinoctial.refine import Refiner
from orbit_opt.search.de import DifferentialEvolution, Generation


@dataclass
class CampaignResult:
    """The end of a campaign: its best point and how it was reached.

    Parameters
    ----------
    status : str
        "converged" (the archive holds an extremal) | "not_converged" | "cancelled".
    chi : array (8,) or None
        The best point (the archive's best, else the lowest J_mod), PARAMETER_NAMES order.
    evaluation : Evaluation or None
        Its evaluation at the refinement tolerance.
    archive : Archive
        The verified extremals (J_mod <= refinement.accept_j_mod).
    evaluations : int
        DE rows evaluated, all restarts.
    generations : int
        DE generations, all restarts.
    wall_time_s : float
        Wall time of the campaign [s].
    history : list, optional
        (restart, generation, best J, median J) per generation.
    refined : list, optional
        (restart, chi, Evaluation) of every polish.
    """
    status: str                     # "converged" | "not_converged" | "cancelled"
    chi: np.ndarray
    evaluation: Evaluation
    archive: Archive
    evaluations: int
    generations: int
    wall_time_s: float
    history: list = field(default_factory=list)   # (restart, generation, best J, median J)
    refined: list = field(default_factory=list)   # (restart, chi, Evaluation) of every polish


def distinct_candidates(gen: Generation, k: int, min_dist: float = 1e-2,
                        pool_fraction: float = 1.0, max_j_mod: float = J_PENALTY) -> list:
    """k distinct individuals spread evenly over the rank order of a population (the final one,
    or the final one pooled with earlier snapshots).

    Distinct: at least min_dist apart (normalised by the population's spread per component)
    from every better one kept; only the best pool_fraction of the distinct ones are
    eligible (for pooled snapshots). Spread rather than top-k, because extremals were found
    from the 30th-50th best individuals of a converged population, whose best sits in a
    local basin.

    Parameters
    ----------
    gen : Generation
        The population and its J_mod costs.
    k : int
        Candidates wanted.
    min_dist : float, optional
        Smallest max-norm distance to a better kept one, in units of the population's spread
        per component.
    pool_fraction : float, optional
        The best fraction of the distinct individuals eligible (at least k of them).
    max_j_mod : float, optional
        Individuals at or above this J_mod (or J_PENALTY) are not candidates.

    Returns
    -------
    list of array (n,)
        Up to k individuals (copies), best first.
    """
    span = np.ptp(gen.population, axis=0) + 1e-300
    order = np.argsort(gen.costs)
    distinct = []
    for i in order:
        if not np.isfinite(gen.costs[i]) or gen.costs[i] >= min(max_j_mod, J_PENALTY):
            break
        x = gen.population[i]
        if all(np.max(np.abs((x - gen.population[j]) / span)) > min_dist for j in distinct):
            distinct.append(i)
    if pool_fraction < 1.0:
        distinct = distinct[:max(k, int(pool_fraction * len(distinct)))]
    if len(distinct) > k:
        picks = np.unique(np.round(np.linspace(0, len(distinct) - 1, k)).astype(int))
        distinct = [distinct[j] for j in picks]
    return [gen.population[i].copy() for i in distinct]


def pooled(gen: Generation, snapshots: list) -> Generation:
    """The final generation together with earlier population snapshots (population, costs).

    Parameters
    ----------
    gen : Generation
        The final generation.
    snapshots : list of (array (N, n), array (N,))
        Earlier (population, costs).

    Returns
    -------
    Generation
        gen with the snapshots' rows appended (gen itself without snapshots).
    """
    if not snapshots:
        return gen
    pop = np.vstack([gen.population] + [p for p, _ in snapshots])
    costs = np.concatenate([gen.costs] + [c for _, c in snapshots])
    return Generation(gen.index, pop, costs, int(np.argmin(costs)), gen.evaluations,
                      gen.stop_reason)


class Campaign:
    """Paper 000's IHM in one object: DE restarts, polishing of each restart's candidates, and
    an archive of verified extremals.

    Parameters
    ----------
    problem : Problem
        Paper 000's problem (its de and refinement settings drive the campaign).
    batch : callable, optional
        batch(rows (m, 8)) -> J_mod (m,); default: TransferEvaluator(problem).batch in this
        process.
    refine : callable, optional
        refine(chi) -> RefineResult; default Refiner(problem).refine when refinement is on.
    candidates_per_run : int, optional
        Candidates polished per restart; default min(refinement.candidates, max(1,
        max_generations // 10)).
    refine_many : callable, optional
        refine_many(list of chi, accept) -> list of RefineResult or None (e.g. a process
        pool's map); with accept, jobs after the first accepted one (in list order) may be
        skipped (None). Default: refine, one after the other.
    on_generation : callable, optional
        on_generation(restart, Generation) after each generation.
    should_stop : callable, optional
        should_stop() -> bool, polled after each generation (cancel).
    log : callable, optional
        log(message) for progress lines.
    snapshot_every : int, optional
        Keep a population snapshot every this many generations for the candidate pool (0: off).
    """
    def __init__(self, problem: Problem, batch: Callable | None = None,
                 refine: Callable | None = None, *, candidates_per_run: int | None = None,
                 refine_many: Callable | None = None,
                 on_generation: Callable | None = None, should_stop: Callable | None = None,
                 log: Callable | None = None, snapshot_every: int = 250):
        self.problem = problem
        if batch is None:
            ev = TransferEvaluator(problem)
            batch = lambda rows: ev.batch(rows)[0]   # noqa: E731
        self.batch = batch
        if refine is None and refine_many is None and problem.refinement.enabled:
            refine = Refiner(problem).refine
        self.refine = refine
        # refine_many(list of chi, accept) -> list of RefineResult or None, e.g. a process
        # pool's map; with accept, jobs after the first accepted one (in list order) may be
        # skipped (None)
        self.refine_many = refine_many or self._refine_in_order
        self.tolerance = problem.refinement.accept_j_mod
        self.final_ev = TransferEvaluator(problem, tol=problem.refinement.integration_tolerance)
        r = problem.refinement
        self.k = candidates_per_run or min(r.candidates, max(1, problem.de.max_generations // 10))
        self.max_candidate_j_mod = r.max_candidate_j_mod
        self.accept = ((lambda res: res.evaluation.j_mod <= self.tolerance)
                       if r.stop_at_first_extremal else None)
        # DE populations often collapse onto one local basin by the last generation; earlier
        # populations still hold the spread the extremals were polished from
        self.snapshot_every = snapshot_every
        self.polished_counts: list[int] = []
        self.on_generation = on_generation or (lambda restart, gen: None)
        self.should_stop = should_stop or (lambda: False)
        self.log = log or (lambda msg: None)

    def _refine_in_order(self, chis, accept=None):
        out = []
        for c in chis:
            out.append(self.refine(c))
            if accept is not None and accept(out[-1]):
                break
        return out + [None] * (len(chis) - len(out))

    def run(self) -> CampaignResult:
        """Run every restart: DE, then the polish of its distinct candidates, each re-evaluated
        at the refinement tolerance and archived when it is an extremal.

        Returns
        -------
        CampaignResult
            The archive's best (or the lowest J_mod point) with the campaign's counts.
        """
        p = self.problem
        d = p.de
        t0 = time.time()
        archive = Archive(tolerance=self.tolerance)
        evaluations = generations = 0
        best_chi, best_e = None, None
        history = []
        refined = []
        cancelled = False
        for restart in range(d.restarts):
            de = DifferentialEvolution(p.lower, p.upper, population=d.population, f=d.f, cr=d.cr,
                                       max_generations=d.max_generations,
                                       tolerance=d.j_mod_tolerance,
                                       stagnation_window=d.stagnation_window,
                                       seed=d.seed + restart, self_adaptive=d.self_adaptive)
            gen = None
            snapshots = []
            for gen in de.iterate(self.batch):
                history.append((restart, gen.index, gen.best_cost, gen.median_cost))
                if self.snapshot_every and gen.index and gen.index % self.snapshot_every == 0:
                    snapshots.append((gen.population.copy(), gen.costs.copy()))
                self.on_generation(restart, gen)
                if self.should_stop():
                    cancelled = True
                    break
            evaluations += de.evaluations
            generations += de.generation
            self.log(f"restart {restart}: DE stopped at generation {gen.index} "
                     f"({gen.stop_reason or 'cancelled'}), best J_mod {gen.best_cost:.3e}")
            cands = distinct_candidates(pooled(gen, snapshots), 1 if cancelled else self.k,
                                        pool_fraction=1.0 if not snapshots else 1.0 / 3.0,
                                        max_j_mod=self.max_candidate_j_mod)
            self.log(f"restart {restart}: polishing {len(cands)} candidates (J_mod < "
                     f"{self.max_candidate_j_mod:g}, at most {self.k})")
            self.polished_counts.append(len(cands))
            if p.refinement.enabled and not cancelled and cands:
                cands = [r.chi for r in self.refine_many(cands, self.accept) if r is not None]
            if not cands:   # nothing worth polishing: the DE best, as it is
                cands = [gen.best.copy()]
            for chi in cands:
                e = self.final_ev.evaluate(chi)
                refined.append((restart, np.array(chi), e))
                if archive.add(chi, e, source=f"restart {restart}"):
                    self.log(f"archive: x7f {e.x7f:.4f}, t_f {e.tf_s:.0f} s, "
                             f"{e.powered_arcs} powered arcs, J_mod {e.j_mod:.2e}")
                if best_e is None or e.j_mod < best_e.j_mod:
                    best_chi, best_e = np.array(chi), e
            if cancelled:
                break
        entry = archive.best()
        if entry is not None:
            best_chi, best_e = entry.chi, entry.evaluation
        status = "cancelled" if cancelled else ("converged" if entry else "not_converged")
        return CampaignResult(status, best_chi, best_e, archive, evaluations, generations,
                              time.time() - t0, history, refined)
