"""method=multistep (paper 001's multi-step strategy), for each dynamics in ROUTES.

1. Global first stage: DE/best/1/exp over chi within the problem's bounds, each row judged on
   the evaluators by a cheap model, the energy-optimal m_f (row kind of the dynamics).
   Two-body (two_body_energy): chi = (t0 [MJD2000], TOF [d]); one Newton solve from zero
   costates, ~0.1-0.3 s; on Earth-Mars it ranks chi like the fuel-optimal m_f, Spearman
   0.905 on a 4 x 4 grid, best point ranked first. CR3BP (cr3bp_energy): chi = (TOF, phases
   / angles) in internal units; each row carries the energy costates of the nearest row
   already solved as a warm start (the ROUTES entry's `warm` columns), so a row still
   depends on its input alone. The paper used an external tool here; this needs no
   hand-given guess, though one may be given (GTOC3 needs it: docs/results/paper001.md).
2. `search.candidates` rows go to the evaluators as jobs (job kind of the dynamics): the
   problem's first guesses (`search.guesses`, also rows of the DE's first population), the
   population's best, then the best rows of other basins among every row the DE evaluated
   (at least BASIN_DIST apart), then the population's next distinct rows (_spread):
   energy -> smoothing continuation (eq. 30) -> exact bang-bang with event-located switches
   -> the NLP over chi maximising m_f with costate gradients, each stage published as
   progress.
3. Each job's record is re-propagated here by the dynamics' independent check; the best
   checked bang-bang optimum is the result, in the stored-solution format.

All random numbers are drawn here or derived from a row's own bytes; rows and jobs depend on
their input alone.
"""
from __future__ import annotations

import numpy as np

from orbit_opt.kinds import Route
from orbit_opt.registry import ROUTES
from orbit_opt.search.de import DifferentialEvolution
from orbit_opt.strategies.base import Cancelled, Outcome, Pipeline

FAILED_COST = 1.0   # any converged row costs -m_f < 0

# bound-normalised Euclidean distance between candidates of different basins (a quarter of
# a unit box's side)
BASIN_DIST = 0.25

WARM_CHUNK = 8      # rows per evaluate call when rows carry warm starts (the audit re-checks
                    # up to 3 rows of each call: bigger chunks cost less of it)

def restart_seed(seed: int, k: int) -> int:
    """The DE seed of restart k (k = 0: the problem's own).

    Parameters
    ----------
    seed : int
        search.seed.
    k : int
        The restart.

    Returns
    -------
    int
        (seed + 1 000 003 k) mod 2^32.
    """
    return int((seed + 1_000_003 * k) % 2**32)

class MultiStepStrategy:
    """method=multistep: paper 001's multi-step strategy for a dynamics in ROUTES.

    Parameters
    ----------
    problem : TwoBodyProblem | CR3BPProblem
        The problem (its search settings drive the DE and the candidates).
    """
    name = "multistep"

    def __init__(self, problem):
        self.problem = problem

    @property
    def route(self) -> Route:
        """The dynamics' Route (registry.ROUTES)."""
        return ROUTES[self.problem.dynamics]

    def bounds(self):
        """The chi box of the DE.

        Returns
        -------
        lower, upper : array (n,)
            Bounds in the route's chi_names order (its units, e.g. MJD2000 and days, or TU and
            rad).
        """
        lo, hi = self.route.bounds(self.problem)
        return np.asarray(lo, float), np.asarray(hi, float)

    def run(self, pipe: Pipeline) -> Outcome:
        """The module's three steps on the pipeline, with DE restarts while no candidate's route
        converges (when the route allows restarts).

        Parameters
        ----------
        pipe : Pipeline
            The pipeline (the route's row and job kinds).

        Returns
        -------
        Outcome
            "converged" with the best checked bang-bang optimum (chi and its record, the highest
            m_f_kg), else "not_converged" with the reasons in note.

        Raises
        ------
        Cancelled
            When the pipeline's cancel flag is set.
        """
        s = self.problem.search
        rt = self.route
        lo, hi = self.bounds()
        gen_no = {"g": 0}
        solved = []        # (scaled chi, warm values) of converged rows, in evaluation order
        outputs = {}       # row bytes -> its outputs
        archive = []       # (rows, costs) of every batch of the current DE

        def with_warm(rows):
            if not rt.warm:
                return rows
            warm = np.zeros((len(rows), rt.warm_rows * rt.warm))
            if solved:
                S = np.array([q for q, _ in solved])
                for i, r in enumerate(rows):
                    d = np.linalg.norm(S - (r - lo) / (hi - lo), axis=1)
                    near = np.argsort(d, kind="stable")[:rt.warm_rows]
                    warm[i, :len(near) * rt.warm] = np.concatenate([solved[j][1] for j in near])
            return np.hstack([rows, warm])

        def batch(rows):
            # warm-started rows go in fixed chunks, each warm-started from all rows solved
            # before it (a solved branch spreads within a generation; the chunks do not
            # depend on the number of evaluators, so neither do the numbers)
            step = WARM_CHUNK if rt.warm else len(rows)
            outs = []
            for a in range(0, len(rows), step):
                part = rows[a:a + step]
                out = pipe.evaluate(rt.row_kind, with_warm(part), generation=gen_no["g"])
                for r, o in zip(part, out):
                    outputs[_key(r)] = o
                    if rt.warm and o[1] > 0.5:
                        solved.append(((r - lo) / (hi - lo), o[2:2 + rt.warm]))
                outs.append(out)
                if pipe.cancelled():
                    raise Cancelled()
            out = np.vstack(outs)
            if rt.costs is not None:
                costs = rt.costs(self.problem, out)
            else:
                costs = np.where(out[:, 1] > 0.5, -out[:, 0], FAILED_COST)
            archive.append((np.asarray(rows, float), np.asarray(costs, float)))
            return costs

        # restarts: a DE from a new seed while no candidate's route converged; the rows
        # solved so far stay as warm starts. Circular -> L1 halo: the first DE of seeds 3,
        # 4, 6, 7 of 1-8 had no flyable row
        # (docs/research-log/cr3bp-halo.md#restarts-2026-12-15-second-session);
        # the route's fuel start along TOF flies some such candidates, so they are tried
        # before a restart ("Fuel start along TOF")
        restarts = s.restarts if rt.restarts else 0
        evaluations, generations, notes, ok, n_cand = 0, 0, [], [], 0
        partial = []       # checked records of routes that stopped short of bang-bang
        names = rt.chi_names(self.problem)
        guesses = np.array([[g[n] for n in names] for g in s.guesses], float)
        period = None if rt.periods is None else np.asarray(rt.periods(self.problem), float)
        for k in range(restarts + 1):
            archive.clear()
            de = DifferentialEvolution(lo, hi, population=s.population, f=s.f, cr=s.cr,
                                       max_generations=s.generations, tolerance=-np.inf,
                                       stagnation_window=max(1, s.generations + 1),
                                       seed=restart_seed(s.seed, k),
                                       initial_rows=guesses if k == 0 else None)
            for gen in de.iterate(batch):
                gen_no["g"] = generations + gen.index + 1
                pipe.generation(k, gen)
                if pipe.cancelled():
                    raise Cancelled()
            evaluations += de.evaluations
            generations += de.generation
            cost_of = _cost_of(archive)
            chosen = _converged_guesses(guesses if k == 0 else (), cost_of, notes)
            cands = _spread(archive, gen.population, gen.costs, s.candidates, hi - lo, chosen,
                            period)
            if cands:
                ok = self._routes(pipe, cost_of, cands, outputs, names, n_cand, notes, partial)
                n_cand += len(cands)
            if ok or k == restarts:
                break
            why = "no candidate's route converged" if cands else "no converged row"
            notes.append(f"DE restart {k + 1} (seed {restart_seed(s.seed, k + 1)}): {why}")
        if not n_cand:
            return Outcome("not_converged", self.name, evaluations=evaluations,
                           generations=generations,
                           note="; ".join(notes + [
                               f"no chi in the bounds has a converged energy-optimal transfer "
                               f"({evaluations} rows evaluated)"]))
        if not ok and partial:
            # the best point found, with the law it reached (e.g. still smoothed when the
            # NLP's budget ran out): never an empty result when a transfer exists
            best = max(partial, key=lambda r: r.record["m_f_kg"])
            law = best.record.get("legs", [{}])[0].get("control", "?")
            return Outcome("not_converged", self.name, np.asarray(best.chi), None, None,
                           evaluations=evaluations, generations=generations,
                           note="; ".join(notes + [
                               f"best point: m_f {best.record['m_f_kg']:.4f} kg, law {law} "
                               f"(not an exact bang-bang optimum, not independently "
                               f"checked)"]), record=best.record)
        if not ok:
            return Outcome("not_converged", self.name, evaluations=evaluations,
                           generations=generations, note="; ".join(notes) or "no route converged")
        best = max(ok, key=lambda r: r.record["m_f_kg"])
        return Outcome("converged", self.name, np.asarray(best.chi), None, None,
                       evaluations=evaluations, generations=generations,
                       note="; ".join(notes), record=best.record)

    def _routes(self, pipe, cost_of, cands, outputs, names, first, notes, partial) -> list:
        """The candidates' jobs (numbered from first + 1 on the progress topic and in the
        notes); returns the bang-bang results whose records pass the independent check, and
        appends to `partial` the checked records of routes that stopped before bang-bang."""
        rt = self.route
        for k, c in enumerate(cands):
            o = outputs[_key(c)]
            pipe.progress("candidate", first + k + 1, {**dict(zip(names, map(float, c))),
                                                       "energy_m_f_kg": float(o[0]),
                                                       "cost": cost_of[_key(c)]})
        payloads = cands if not rt.warm else [
            np.r_[c, outputs[_key(c)][2:2 + rt.warm]] for c in cands]
        # (every population row was evaluated by batch, so its outputs are there)
        pipe.state("refining")
        results = pipe.jobs(rt.job_kind, payloads)
        pipe.state("running")
        notes += [f"candidate {first + k}: {r.note}" for k, r in enumerate(results)
                  if r is not None]
        ok = []
        for k, r in enumerate(results):
            if r is None or r.record is None or r.chi is None:
                continue
            if r.values.get("bang_bang") != 1.0:
                # a smoothed law (the route stopped early): never a converged result, but the
                # best point of a not_converged one (the independent checks cover bang-bang
                # laws only, so the note says it is unchecked)
                partial.append(r)
                continue
            # re-propagated here: an evaluator's record never becomes the result unchecked
            why = rt.check(r.record)
            if why:
                notes.append(f"candidate {first + k}: its record does not re-propagate "
                             f"({'; '.join(why)})")
            else:
                ok.append(r)
        return ok

def _key(row) -> bytes:
    """A row's identity: its float64 bytes (outputs and costs are looked up by it)."""
    return np.asarray(row, float).tobytes()


def _cost_of(archive) -> dict:
    """Row bytes -> its DE cost, over the archive's batches."""
    return {_key(r): float(c) for rows, costs in archive for r, c in zip(rows, costs)}


def _gap(a, b, period):
    """a - b, the periodic components (finite period) taken the short way round."""
    d = np.asarray(a, float) - np.asarray(b, float)
    if period is None:
        return d
    per = np.asarray(period, float)
    on = np.isfinite(per)
    d[on] = (d[on] + per[on] / 2) % per[on] - per[on] / 2
    return d


def _distinct(pop, costs, k, span, min_dist=0.05, chosen=(), norm=np.inf, period=None) -> list:
    """The k best converged rows at least min_dist (bound-normalised; norm: numpy's vector
    norm order, default the largest component; phases with a finite `period` measured the
    short way round) apart and from the rows already `chosen` (which are returned first)."""
    out = [np.asarray(q, float) for q in chosen]
    for i in np.argsort(costs, kind="stable"):
        if len(out) >= k:
            break
        if costs[i] >= FAILED_COST:
            break
        if all(np.linalg.norm(_gap(pop[i], q, period) / span, ord=norm) > min_dist
               for q in out):
            out.append(pop[i].copy())
    return out


def _converged_guesses(guesses, cost_of, notes) -> list:
    """The first guesses (search.guesses, chi rows) whose energy-optimal row converged; a note
    for each that did not."""
    out = []
    for j, g in enumerate(guesses):
        if cost_of.get(_key(g), FAILED_COST) < FAILED_COST:
            out.append(np.asarray(g, float))
        else:
            notes.append(f"search.guesses[{j}]: its energy-optimal transfer did not converge; "
                         "not routed")
    return out


def _spread(archive, pop, costs, k, span, chosen=(), period=None) -> list:
    """The route's candidates: the chosen rows (first guesses), the final population's best
    row, then the best rows of the whole DE (every row evaluated) in other basins, at least
    BASIN_DIST apart; then, if the archive holds no other basin, the population's next
    distinct rows (_distinct); k in all.

    DE/best/1 pulls its population into one basin, and the cheap model may rank basins in
    another order than the fuel-optimal m_f: on an Earth-Venus rendezvous of a user's
    (bench/generality.py) the default DE's population sat at t0 9600-9652 while one of its
    rows at t0 9528, TOF 450 d, ranked 5 kg lower by the energy model, led to a fuel optimum
    3 kg higher (research/archive_basins.py)."""
    chosen = list(chosen)[:k]
    first = _distinct(pop, costs, len(chosen) + 1, span, chosen=chosen, period=period)[:k]
    if not first or len(first) == k:
        return first
    rows = np.vstack([r for r, _ in archive])
    cost = np.concatenate([c for _, c in archive])
    spread = _distinct(rows, cost, k, span, min_dist=BASIN_DIST, chosen=first, norm=2,
                       period=period)
    return _distinct(pop, costs, k, span, chosen=spread, period=period)
