"""Paper 001 step (1) for a GTO departure (section 5.4.2, 5.5.2): choose the GTO orientation
omega [rad] (angle between the synodic x axis and the apsidal line, Delta v0 = 0) that
maximises the orbital energy reached after tau_max TU of tangential maximum thrust (eq. 42).

The paper used a particle swarm. Here: the project's own seeded DE/best/1/exp
(orbit_opt/de.py, the same one the pipeline's global stage runs, so a run is reproducible
from its seed and needs no extra dependency), then a bounded golden-section polish of the
best point in its local valley (the end energy after ~60 revolutions is a rapidly varying
function of omega, so DE alone leaves ~1e-3 rad on the table). Each evaluation is one
spiral propagation (~20-40 ms).

With the optional initial impulse (section 5.4.1-5.4.2: chi0 = [omega; Delta v;
u_(alpha, delta)], the kick at the GTO perigee, `search_departure`): two seeds are evaluated
first, the no-kick optimum (omega*, dv0 = lower bound, 0, 0) and a full prograde kick at
omega*, so the result is never below the no-kick one when 0 is inside the bounds; then the
same DE over (omega, dv0, alpha0, delta0) jointly (or (dv0, alpha0, delta0) at a given
omega) from a random population (seeding it with omega* made DE/best/1 collapse onto that
valley, measured); then (omega searched) the 1-D omega search above at the DE's best kick;
then bounded Powell polishes of all the variables (omega within +-polish_halfwidth,
re-centred while it ends on that box's edge) from the best point and from each seed. After
~60 revolutions the end energy is set by where the lunar encounters fall, so the landscape
is extremely rugged and the result depends on the budget and the seed (measured,
docs/research-log/cr3bp-halo.md): it is the best point this budget found, not a certified
global maximum.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from orbit_opt.cr3bp import spiral
from orbit_opt.search.de import DifferentialEvolution

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class OmegaSearchOptions:
    population: int = 16
    generations: int = 12
    f: float = 0.8
    cr: float = 0.9
    seed: int = 1
    polish_halfwidth: float = 0.01      # rad, around the DE best
    energy: str = "kepler"             # "kepler" or "jacobi" (spiral.ENERGIES)


@dataclass
class OmegaSearchResult:
    omega: float                # rad in [0, 2 pi)
    energy: float               # the objective at omega [L^2/TU^2]
    evaluations: int
    wall_s: float
    samples: list               # (omega, energy) of every evaluation


def search_omega(rp_lu: float, ra_lu: float, tau_max: float, mu: float, T: float, c: float,
                 opts: OmegaSearchOptions = OmegaSearchOptions(),
                 kick_vu: tuple = (0.0, 0.0, 0.0)) -> OmegaSearchResult:
    """omega in [0, 2 pi] maximising the spiral's end energy after tau_max TU; kick_vu =
    (dv0 [L/TU], alpha0, delta0) a given perigee kick (spiral.gto_start_state; the default
    none is the plain perigee state)."""
    if opts.energy not in spiral.ENERGIES:
        raise ValueError(f"energy must be one of {sorted(spiral.ENERGIES)}, got {opts.energy!r}")
    t0 = time.perf_counter()
    samples = []

    def energy(om):
        s0 = spiral.gto_start_state(rp_lu, ra_lu, float(om) % TWO_PI, mu, *kick_vu)
        e = spiral.final_energy(s0, tau_max, mu, T, c, opts.energy)
        samples.append((float(om) % TWO_PI, e))
        return e

    de = DifferentialEvolution([0.0], [TWO_PI], population=opts.population, f=opts.f,
                               cr=opts.cr, max_generations=opts.generations,
                               tolerance=-np.inf, stagnation_window=opts.generations + 1,
                               seed=opts.seed)
    gen = None
    for gen in de.iterate(lambda rows: np.array([-energy(r[0]) for r in rows])):
        pass
    om_best = float(gen.best[0])
    h = opts.polish_halfwidth
    res = minimize_scalar(lambda om: -energy(om), bounds=(om_best - h, om_best + h),
                          method="bounded", options={"xatol": 1e-9})
    best = max(samples, key=lambda s: s[1])
    return OmegaSearchResult(best[0], best[1], len(samples), time.perf_counter() - t0,
                             samples)


@dataclass(frozen=True)
class KickSearchOptions:
    population: int = 40
    generations: int = 30
    f: float = 0.8
    cr: float = 0.9
    seed: int = 1
    polish_halfwidth: float = 0.01      # rad of omega around the DE best
    polish_maxfev: int = 240            # spirals of one Powell polish
    polish_rounds: int = 2              # Powell re-centrings at most (omega on the box edge)
    polish_starts: int = 3              # Powell from the best point, then from the seeds
    seed_de: bool = False               # the seeds in the DE's initial population
    energy: str = "kepler"


@dataclass
class DepartureSearchResult:
    omega: float                # rad in [0, 2 pi)
    dv0_vu: float               # kick magnitude [L/TU]
    alpha0: float               # rad in [-pi, pi]
    delta0: float               # rad in [-pi/2, pi/2]
    energy: float               # the objective there [L^2/TU^2]
    evaluations: int            # spirals of this search (not counting the no-kick one)
    wall_s: float
    omega_no_kick: float        # the no-kick optimum the search started from
    energy_no_kick: float
    samples: list               # (omega, dv0_vu, alpha0, delta0, energy) of every evaluation


def _wrap_pi(a):
    return (float(a) + math.pi) % TWO_PI - math.pi


def search_departure(rp_lu: float, ra_lu: float, tau_max: float, mu: float, T: float, c: float,
                     dv0_bounds_vu: tuple, opts: KickSearchOptions = KickSearchOptions(),
                     omega: float | None = None,
                     no_kick: tuple | None = None) -> DepartureSearchResult:
    """(omega, dv0, alpha0, delta0) maximising the spiral's end energy after tau_max TU, the
    spiral starting at the GTO perigee plus the kick (spiral.gto_start_state, m = m0: the
    kick costs no low-thrust propellant). omega given: only the kick is searched.
    no_kick = (omega*, energy*) of the no-kick search (search_omega) when omega is searched;
    None runs it here with the same seed and energy."""
    if opts.energy not in spiral.ENERGIES:
        raise ValueError(f"energy must be one of {sorted(spiral.ENERGIES)}, got {opts.energy!r}")
    lo, hi = (float(v) for v in dv0_bounds_vu)
    if not 0.0 <= lo < hi:
        raise ValueError(f"dv0 bounds must be 0 <= lower < upper, got {dv0_bounds_vu!r}")
    t0 = time.perf_counter()
    samples = []

    def energy(om, dv, al, de):
        om, al = float(om) % TWO_PI, _wrap_pi(al)
        s0 = spiral.gto_start_state(rp_lu, ra_lu, om, mu, float(dv), al, float(de))
        e = spiral.final_energy(s0, tau_max, mu, T, c, opts.energy)
        samples.append((om, float(dv), al, float(de), e))
        return e

    if omega is None:
        if no_kick is None:
            r = search_omega(rp_lu, ra_lu, tau_max, mu, T, c,
                             OmegaSearchOptions(energy=opts.energy, seed=opts.seed))
            no_kick = (r.omega, r.energy)
        om0, e0 = float(no_kick[0]), float(no_kick[1])
        full = lambda x: energy(*x)                                  # noqa: E731
        lower = np.array([0.0, lo, -math.pi, -math.pi / 2])
        upper = np.array([TWO_PI, hi, math.pi, math.pi / 2])
        seeds = [[om0, lo, 0.0, 0.0], [om0, hi, 0.0, 0.0]]
    else:
        om0 = float(omega) % TWO_PI
        e0 = spiral.final_energy(spiral.gto_perigee_state(rp_lu, ra_lu, om0, mu), tau_max,
                                 mu, T, c, opts.energy)
        full = lambda x: energy(om0, *x)                             # noqa: E731
        lower = np.array([lo, -math.pi, -math.pi / 2])
        upper = np.array([hi, math.pi, math.pi / 2])
        seeds = [[lo, 0.0, 0.0], [hi, 0.0, 0.0]]
    for x in seeds:
        full(x)
    pop = None
    if opts.seed_de:
        rng = np.random.default_rng(opts.seed)
        pop = lower + rng.random((opts.population, len(lower))) * (upper - lower)
        pop[:len(seeds)] = seeds
    de = DifferentialEvolution(lower, upper, population=opts.population, f=opts.f,
                               cr=opts.cr, max_generations=opts.generations,
                               tolerance=-np.inf, stagnation_window=opts.generations + 1,
                               seed=opts.seed, initial_population=pop)
    gen = None
    for gen in de.iterate(lambda rows: np.array([-full(r) for r in rows])):
        pass
    x_best = np.array(gen.best, float)
    if omega is None:
        kick = tuple(float(v) for v in x_best[1:])
        r = search_omega(rp_lu, ra_lu, tau_max, mu, T, c,
                         OmegaSearchOptions(energy=opts.energy, seed=opts.seed), kick_vu=kick)
        samples += [(om, *kick, e) for om, e in r.samples]
    h = opts.polish_halfwidth

    def polish(start):
        """Powell from one sample, re-centred while omega ends on the box edge."""
        best = start
        for _ in range(opts.polish_rounds):
            x0 = np.array(best[:4] if omega is None else best[1:4], float)
            x0[-2] = min(max(x0[-2], -math.pi), math.pi)
            pl, pu = lower.copy(), upper.copy()
            if omega is None:
                pl[0], pu[0] = x0[0] - h, x0[0] + h
            k = len(samples)
            minimize(lambda x: -full(x), x0, method="Powell", bounds=list(zip(pl, pu)),
                     options=dict(maxfev=opts.polish_maxfev, xtol=1e-9, ftol=1e-13))
            new = max(samples[k:] + [best], key=lambda s: s[4])
            moved = omega is None and new[4] > best[4] and \
                abs((new[0] - x0[0] + math.pi) % TWO_PI - math.pi) > 0.9 * h
            best = new
            if not moved:
                break

    # polish the best point so far, then the seeds (the landscape is dominated by where the
    # lunar encounters fall: a seed's own valley can beat the DE's)
    starts = [max(samples, key=lambda s: s[4])]
    starts += [s for s in samples[:len(seeds)] if s not in starts]
    if opts.polish_maxfev > 0:
        for st in starts[:opts.polish_starts]:
            polish(st)
    best = max(samples, key=lambda s: s[4])
    return DepartureSearchResult(best[0], best[1], best[2], best[3], best[4], len(samples),
                                 time.perf_counter() - t0, om0, e0, samples)
