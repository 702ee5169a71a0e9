"""DE/best/1/exp as paper 000 section 4.2 describes it, as a generation iterator.

- Initial population uniform in the bounds (eq. 26).
- Mutation psi(i) = chi(best) + F (chi(q) - chi(r)), q != r != i, for every i except the
  current best, which is carried over unmutated (and not re-evaluated).
- Exponential crossover (Storn & Price 1997): from a random start, copy consecutive
  components of the mutant while rand < CR, at least one and at most n.
- Out-of-bounds components are clipped to the bound (the paper; pygmo resamples instead).
- Selection: the trial replaces its target when J_trial <= J_target (ties move, so the
  population can drift across the all-coast plateau, where J_mod is constant).
- Stops at J_mod < tolerance, at max generations, or after `stagnation_window`
  generations without improvement of the best.

Option `self_adaptive=True` (jDE, Brest et al. 2006, as pygmo's sade variant_adptv=1): each
individual carries its own F and CR, regenerated with probability 0.1 before its trial
(F in [0.1, 1], CR in [0, 1]) and kept when the trial survives. The paper's fixed F, CR is
the default.

All random numbers come from one seeded generator in the solver, so a run is the same however
the batch function spreads its rows over processes or nodes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

BatchFn = Callable[[np.ndarray], np.ndarray]   # rows (m, n) -> J_mod (m,)


@dataclass
class Generation:
    """One DE generation: the population after selection and its costs.

    Parameters
    ----------
    index : int
        Generation number (0 = initial population).
    population : array (N, n)
        The individuals, in the bounds' units.
    costs : array (N,)
        Their costs (J_mod for paper 000, -m_f or a failure cost for multistep); non-finite
        costs are stored as inf.
    best_index : int
        Row of the lowest cost.
    evaluations : int
        Rows evaluated so far (cumulative).
    stop_reason : str, optional
        "" (go on), "tolerance", "max_generations" or "stagnation".
    """
    index: int              # 0 = initial population
    population: np.ndarray  # (N, n)
    costs: np.ndarray       # (N,)
    best_index: int
    evaluations: int        # cumulative
    stop_reason: str = ""   # "", "tolerance", "max_generations", "stagnation"

    @property
    def best(self) -> np.ndarray:
        """The best individual, array (n,)."""
        return self.population[self.best_index]

    @property
    def best_cost(self) -> float:
        """The lowest cost."""
        return float(self.costs[self.best_index])

    @property
    def median_cost(self) -> float:
        """The population's median cost."""
        return float(np.median(self.costs))


class DifferentialEvolution:
    """DE/best/1/exp over a box; `ask`/`tell` for distributed use, `run`/iteration for local.

    Parameters
    ----------
    lower, upper : array (n,)
        The box (eq. 26), each lower < upper; trials are clipped to it.
    population : int, optional
        N, the population size (>= 4; paper 000 Table 1: 100).
    f : float, optional
        Mutation factor F (paper 000: 0.8).
    cr : float, optional
        Crossover probability CR (paper 000: 0.7).
    max_generations : int, optional
        Stop after this many generations.
    tolerance : float, optional
        Stop when the best cost falls below it (J_mod < tolerance).
    stagnation_window : int, optional
        Stop after this many generations without improvement of the best.
    seed : int, optional
        Seed of the one generator every random number comes from.
    initial_population : array (N, n), optional
        Start from these rows (clipped to the box) instead of a uniform sample.
    initial_rows : array (k, n), optional
        Rows (k <= N, clipped to the box) that replace the first k of the initial
        population, the rest drawn as without them (first guesses).
    self_adaptive : bool, optional
        jDE: each individual carries its own F and CR (module docstring).

    Raises
    ------
    ValueError
        For bounds of different shapes or with lower >= upper, population < 4, or an initial
        population of the wrong shape, or more initial rows than N.
    """

    def __init__(self, lower, upper, *, population: int = 100, f: float = 0.8, cr: float = 0.7,
                 max_generations: int = 3000, tolerance: float = 1e-3,
                 stagnation_window: int = 300, seed: int = 1, initial_population=None,
                 self_adaptive: bool = False, initial_rows=None):
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        if self.lower.shape != self.upper.shape or not np.all(self.lower < self.upper):
            raise ValueError("DE bounds: every lower must be < upper")
        if population < 4:
            raise ValueError("DE population must be >= 4")
        self.n = len(self.lower)
        self.N = int(population)
        self.F = float(f)
        self.CR = float(cr)
        self.max_generations = int(max_generations)
        self.tolerance = float(tolerance)
        self.stagnation_window = int(stagnation_window)
        self.rng = np.random.default_rng(seed)
        if initial_population is not None:
            pop = np.clip(np.asarray(initial_population, float), self.lower, self.upper)
            if pop.shape != (self.N, self.n):
                raise ValueError(f"initial population must be {(self.N, self.n)}")
        else:
            pop = self.lower + self.rng.random((self.N, self.n)) * (self.upper - self.lower)
        if initial_rows is not None and len(initial_rows):
            rows = np.clip(np.asarray(initial_rows, float).reshape(-1, self.n), self.lower,
                           self.upper)
            if len(rows) > self.N:
                raise ValueError(f"{len(rows)} initial rows for a population of {self.N}")
            pop[:len(rows)] = rows
        self.population = pop
        self.self_adaptive = bool(self_adaptive)
        self.F_i = np.full(self.N, self.F)
        self.CR_i = np.full(self.N, self.CR)
        self._trial_F = self._trial_CR = None
        self.costs: np.ndarray | None = None
        self.generation = 0
        self.evaluations = 0
        self._best_history: list[float] = []
        self._pending: tuple[np.ndarray, np.ndarray] | None = None

    # ---- ask / tell ---------------------------------------------------------------------------
    def ask(self) -> tuple[np.ndarray, np.ndarray]:
        """(indices, rows) to evaluate next: the initial population, then each trial population.

        The current best is not in a trial population (it is carried over unmutated).

        Returns
        -------
        indices : array (m,) of int
            The population rows the trials would replace.
        rows : array (m, n)
            The rows to evaluate, inside the box.
        """
        if self.costs is None:
            idx = np.arange(self.N)
            self._pending = (idx, self.population.copy())
            return self._pending
        best = int(np.argmin(self.costs))
        idx = np.array([i for i in range(self.N) if i != best])
        trials = np.empty((len(idx), self.n))
        tF = self.F_i[idx].copy()
        tCR = self.CR_i[idx].copy()
        for row, i in enumerate(idx):
            if self.self_adaptive:
                if self.rng.random() < 0.1:
                    tF[row] = 0.1 + 0.9 * self.rng.random()
                if self.rng.random() < 0.1:
                    tCR[row] = self.rng.random()
            q, r = self._two_others(i)
            mutant = self.population[best] + tF[row] * (self.population[q] - self.population[r])
            trials[row] = self._crossover(self.population[i], mutant, tCR[row])
        self._trial_F, self._trial_CR = tF, tCR
        trials = np.clip(trials, self.lower, self.upper)
        self._pending = (idx, trials)
        return self._pending

    def tell(self, costs) -> Generation:
        """The costs of the rows last asked for: selection, then the new generation.

        A trial replaces its target when its cost is <= the target's (ties move).

        Parameters
        ----------
        costs : array (m,)
            One cost per asked row, in ask's order; non-finite costs count as inf.

        Returns
        -------
        Generation
            The population after selection, with its stop reason ("" to go on).

        Raises
        ------
        ValueError
            When the number of costs differs from the rows asked.
        """
        idx, rows = self._pending
        costs = np.asarray(costs, float)
        if costs.shape != (len(idx),):
            raise ValueError("tell: one cost per asked row")
        costs = np.where(np.isfinite(costs), costs, np.inf)
        self.evaluations += len(idx)
        if self.costs is None:
            self.costs = costs.copy()
        else:
            better = costs <= self.costs[idx]
            self.population[idx[better]] = rows[better]
            self.costs[idx[better]] = costs[better]
            self.F_i[idx[better]] = self._trial_F[better]
            self.CR_i[idx[better]] = self._trial_CR[better]
            self.generation += 1
        self._pending = None
        best = int(np.argmin(self.costs))
        self._best_history.append(float(self.costs[best]))
        return Generation(self.generation, self.population, self.costs, best, self.evaluations,
                          self._stop_reason())

    def _stop_reason(self) -> str:
        best = self._best_history[-1]
        if best < self.tolerance:
            return "tolerance"
        if self.generation >= self.max_generations:
            return "max_generations"
        w = self.stagnation_window
        if len(self._best_history) > w and not best < self._best_history[-1 - w]:
            return "stagnation"
        return ""

    # ---- operators ----------------------------------------------------------------------------
    def _two_others(self, i: int) -> tuple[int, int]:
        while True:
            q, r = self.rng.integers(0, self.N, size=2)
            if q != r and q != i and r != i:
                return int(q), int(r)

    def _crossover(self, target: np.ndarray, mutant: np.ndarray, cr: float) -> np.ndarray:
        trial = target.copy()
        k = int(self.rng.integers(0, self.n))
        L = 0
        while True:
            trial[(k + L) % self.n] = mutant[(k + L) % self.n]
            L += 1
            if L >= self.n or not self.rng.random() < cr:
                break
        return trial

    # ---- local driver ---------------------------------------------------------------------------
    def iterate(self, batch: BatchFn) -> Iterator[Generation]:
        """Yield every generation (0 = initial population) until a stop rule fires.

        Parameters
        ----------
        batch : callable
            batch(rows (m, n)) -> costs (m,).

        Yields
        ------
        Generation
            Each generation, the last with a non-empty stop_reason.
        """
        while True:
            _, rows = self.ask()
            gen = self.tell(batch(rows))
            yield gen
            if gen.stop_reason:
                return

    def run(self, batch: BatchFn) -> Generation:
        """Run iterate(batch) to its end.

        Parameters
        ----------
        batch : callable
            batch(rows (m, n)) -> costs (m,).

        Returns
        -------
        Generation
            The last generation (its stop_reason says why it stopped).
        """
        gen = None
        for gen in self.iterate(batch):
            pass
        return gen
