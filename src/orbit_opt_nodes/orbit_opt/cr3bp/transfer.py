"""From the search space to a verified fuel-optimal CR3BP transfer (paper 001 section 5.4.3).

Stages (each timed and logged):
1. global  seeded scrambled-Sobol sample of chi over the problem's box (no hand-given
           guess); at each point the energy-optimal TPBVP (cheap, no switching structure) is
           solved from ACT starts (act.py, Table 10 box) and from the energy costates of the
           nearest point already solved; its energy-optimal final mass ranks the points;
2. fuel    at the best `top_k` points: fuel start at p = 1 from the energy costates, then
           smoothing continuation up to p_nlp;
3. nlp-smooth  SLSQP over chi on the smoothed (fixed p_nlp) extremal family, which stays
           smooth where bang-bang arcs are born; keeps the best;
4. bang-bang   continuation p_nlp -> p_max and the exact bang-bang solve (switches located
           as events);
5. nlp-bb  SLSQP over chi on bang-bang extremals with costate gradients, from stage 4.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from orbit_opt.cr3bp import tof_walk
from orbit_opt.cr3bp.act import act_to_costates
from orbit_opt.cr3bp.leg import CR3BPRouteOptions, LegResult, LegSolver
from orbit_opt.cr3bp.nlp import ChiEvaluator, Point, optimise_tr


@dataclass(frozen=True)
class PipelineOptions:
    """Settings of solve_transfer's stages.

    Parameters
    ----------
    n_global : int, optional
        Sobol points of the global stage (a power of 2 is balanced).
    energy_starts : int, optional
        ACT starts per point in the global stage.
    smooth_nlp : bool, optional
        Run stage 3, the NLP on the smoothed family (slow).
    bb_radius : float, optional
        Trust box (scaled chi) of the bang-bang NLP.
    top_k : int, optional
        Best global points carried to the fuel stage.
    p_nlp : float, optional
        Smoothing parameter (eq. 30) of the fuel stage's end and the smoothed NLP.
    nlp_iter_smooth : int, optional
        SLSQP iterations per round of the smoothed NLP.
    nlp_iter_bb : int, optional
        SLSQP iterations per round of the bang-bang NLP.
    bb_rounds : int, optional
        Re-centred rounds of the bang-bang NLP (nlp.optimise_tr).
    seed : int, optional
        Seed of the Sobol sample and the ACT starts.
    tangential_starts : tuple of float, optional
        Extra energy starts per point: ACT (0, 0, 0, 0, k T_max, 0), thrust k T_max along the
        velocity (multi-revolution geocentric departures).
    util_max : float or None, optional
        Rank the global points by energy m_f minus (utilisation - util_max)+ (None: by energy
        m_f alone).
    route : CR3BPRouteOptions, optional
        The leg route's settings (ACT box, fuel starts, bang-bang walk).
    """
    n_global: int = 64               # Sobol points (a power of 2 is balanced)
    energy_starts: int = 4           # ACT starts per point in the global stage
    smooth_nlp: bool = False         # stage 3 (slow: see docs/research-log/cr3bp-halo.md)
    bb_radius: float = 0.005         # trust box (scaled chi) of the bang-bang NLP
    top_k: int = 3
    p_nlp: float = 64.0
    nlp_iter_smooth: int = 40
    nlp_iter_bb: int = 15
    bb_rounds: int = 60
    seed: int = 7
    # extra energy starts per point: ACT (0, 0, 0, 0, k T_max, 0) = thrust along the
    # velocity, magnitude k T_max, turning with the velocity frame (multi-revolution
    # geocentric departures, where random ACT starts almost never converge)
    tangential_starts: tuple = ()
    # rank the global points by energy m_f minus (utilisation - util_max)+, utilisation =
    # energy propellant / (T_max / c x TOF) (as cr3bp/work.row_costs); None: by
    # energy m_f alone
    util_max: float | None = None
    route: CR3BPRouteOptions = CR3BPRouteOptions()


@dataclass
class TransferSolution:
    """The result of solve_transfer.

    Parameters
    ----------
    chi : array (n,)
        The optimum, in the problem's chi_names order (phases wrapped into their box).
    res : LegResult
        Its bang-bang leg.
    grad : array (n,)
        Costate gradient of m_f there [m0 per chi unit].
    stages : list, optional
        (name, wall_s, info) per stage.
    candidates : list, optional
        (energy m_f [m0 units], chi) of the top_k global points.
    """
    chi: np.ndarray
    res: LegResult
    grad: np.ndarray                 # costate gradient of m_f (internal / unit chi)
    stages: list = field(default_factory=list)   # (name, wall_s, info)
    candidates: list = field(default_factory=list)

    @property
    def converged(self):
        """Whether the final leg is a converged bang-bang extremal."""
        return self.res.converged


def global_energy_stage(problem, leg: LegSolver, opts: PipelineOptions):
    """[(energy m_f, chi, z_energy)] over a seeded Sobol sample, best first.

    At each point the energy TPBVP is solved from the two nearest solved points' costates,
    the tangential starts and opts.energy_starts ACT starts (first solution kept).

    Parameters
    ----------
    problem : HaloToHaloProblem | CircularToHaloProblem | GtoToHaloProblem
        The transfer.
    leg : LegSolver
        The shooter.
    opts : PipelineOptions
        n_global, energy_starts, seed, tangential_starts, util_max, route.

    Returns
    -------
    list of (float, array (n,), array (6,))
        (energy-optimal m_f [m0 units], chi, lambda(t0)) of every converged point, by energy
        m_f (or by the utilisation-penalised key when opts.util_max is set).
    """
    lo, hi = problem.lower(), problem.upper()
    from scipy.stats import qmc   # lazy: scipy.stats costs ~0.4 s of every node's start
    sob = qmc.Sobol(len(lo), scramble=True, seed=opts.seed)
    pts = lo + sob.random(opts.n_global) * (hi - lo)
    ro = CR3BPRouteOptions(energy_starts=opts.energy_starts, seed=opts.seed,
                      act_lower=opts.route.act_lower, act_upper=opts.route.act_upper)
    done = []
    for k, chi in enumerate(pts):
        x0, xf, tof = problem.boundary(chi)
        extra = []
        if done:
            s = (chi - lo) / (hi - lo)
            near = sorted(done, key=lambda d: np.linalg.norm((d[1] - lo) / (hi - lo) - s))
            extra = [d[2] for d in near[:2]]
        extra = extra + [act_to_costates([0.0, 0.0, 0.0, 0.0, k * leg.T, 0.0], x0, leg.mu,
                                         problem.act_origin) for k in opts.tangential_starts]
        sols = leg.energy_solutions(x0, xf, tof, ro, problem.act_origin, extra,
                                    seed=k, max_solutions=1, max_nfev=40)
        if sols and np.isfinite(sols[0][0]):
            done.append((sols[0][0], chi, sols[0][1]))
    if opts.util_max is None:
        done.sort(key=lambda d: -d[0])
        return done

    def key(d):
        x0 = problem.boundary(d[1])[0]
        m_dep = x0[6] if len(x0) > 6 else 1.0
        util = (m_dep - d[0]) / (leg.T / leg.c * float(d[1][0]))
        return -(d[0] - max(0.0, util - opts.util_max))
    done.sort(key=key)
    return done


def solve_transfer(problem, opts: PipelineOptions = PipelineOptions(), log=None,
                   leg: LegSolver | None = None) -> TransferSolution:
    """From the search space to a verified fuel-optimal transfer: the module's five stages.

    Parameters
    ----------
    problem : HaloToHaloProblem | CircularToHaloProblem | GtoToHaloProblem
        The transfer.
    opts : PipelineOptions, optional
        The stages' settings.
    log : callable, optional
        log(message) after each stage.
    leg : LegSolver, optional
        The shooter (default: one for the problem's spacecraft and constants).

    Returns
    -------
    TransferSolution
        The bang-bang optimum with its costate gradient and the stage log.

    Raises
    ------
    RuntimeError
        When a stage finds nothing: no energy solution in the box, no smoothed solution from
        the best points, or no converged bang-bang extremal.
    """
    log = log or (lambda *a: None)
    leg = leg or LegSolver(problem.spacecraft, problem.constants)
    stages = []
    t = time.perf_counter()
    cands = global_energy_stage(problem, leg, opts)
    stages.append(("global", time.perf_counter() - t,
                   dict(points=opts.n_global, energy_converged=len(cands),
                        best_energy_m_f=cands[0][0] if cands else None)))
    log(f"global: {len(cands)}/{opts.n_global} energy solutions, best energy m_f "
        f"{cands[0][0] * problem.spacecraft.m0_kg if cands else float('nan'):.4f} kg, "
        f"{stages[-1][1]:.2f} s")
    if not cands:
        raise RuntimeError("global stage: no energy solution anywhere in the box")

    ro_nlp = CR3BPRouteOptions(p_max=opts.p_nlp, lambda_m0_values=opts.route.lambda_m0_values,
                          scale_factors=opts.route.scale_factors)
    ev_s = ChiEvaluator(problem, leg=leg, law="fuel_exp", p=opts.p_nlp)
    smooth = []
    t = time.perf_counter()
    for em, chi, ze in cands[: opts.top_k]:
        flown = tof_walk.fly(problem, leg, chi, ze, ro_nlp)     # along TOF if it fails at chi
        if flown.z is None:
            continue
        chi, z1 = flown.chi, flown.z
        x0, xf, tof = problem.boundary(chi)
        z, p = leg.continuation(x0, xf, tof, z1, 1.0, ro_nlp)
        if p < opts.p_nlp:
            continue
        r = leg.result(x0, xf, tof, z, "fuel_exp", p)
        if r.converged:
            smooth.append(ev_s.add(chi, r))
    stages.append(("fuel", time.perf_counter() - t, dict(started=len(smooth))))
    log(f"fuel: {len(smooth)}/{min(opts.top_k, len(cands))} smoothed (p = {opts.p_nlp:g}) "
        f"starts, {stages[-1][1]:.2f} s")
    if not smooth:
        raise RuntimeError("fuel stage: no smoothed solution from the best energy points")

    t = time.perf_counter()
    results = []
    for st in smooth:
        if opts.smooth_nlp:
            o = optimise_tr(ev_s, st, maxiter=opts.nlp_iter_smooth, ftol=1e-10)
            log(f"  nlp-smooth from chi {np.round(st.chi, 4)}: m_f "
                f"{o.res.m_f * problem.spacecraft.m0_kg:.4f} kg at {np.round(o.chi, 5)} "
                f"({o.nfev} evaluations)")
            results.append((o.res.m_f, o.chi, o.res.z))
        else:
            results.append((st.m_f, st.chi, st.res.z))
    results.sort(key=lambda o: -o[0])
    if opts.smooth_nlp:
        stages.append(("nlp-smooth", time.perf_counter() - t, {}))
        log(f"nlp-smooth: m_f {results[0][0] * problem.spacecraft.m0_kg:.4f} kg, "
            f"{stages[-1][1]:.2f} s")

    t = time.perf_counter()
    bbs = []
    for m_s, chi, zs in results:
        x0, xf, tof = problem.boundary(chi)
        r, z, p = leg.to_bang_bang(x0, xf, tof, zs, opts.p_nlp, opts.route)
        if r.converged:
            bbs.append(Point(np.array(chi), r))
    bbs.sort(key=lambda q: -q.m_f)
    bb = bbs[0] if bbs else None
    stages.append(("bang-bang", time.perf_counter() - t,
                   dict(converged=bb is not None, p_reached=p)))
    if bb is None:
        raise RuntimeError("bang-bang stage: no converged bang-bang extremal")
    log(f"bang-bang: m_f {bb.m_f * problem.spacecraft.m0_kg:.4f} kg, "
        f"{len(bb.res.switch_times)} switches (p reached {p:g}), {stages[-1][1]:.2f} s")

    t = time.perf_counter()
    ev_b = ChiEvaluator(problem, leg=leg)
    ev_b.archive.append(bb)
    ob = optimise_tr(ev_b, bb, radius=opts.bb_radius, rounds=opts.bb_rounds,
                     maxiter=opts.nlp_iter_bb)
    final = Point(ob.chi, ob.res) if ob.res.m_f >= bb.m_f else bb
    final = Point(ev_b.wrap(final.chi), final.res)      # a phase back inside its box
    grad = ev_b.costate_gradient(final.chi, final.res)
    stages.append(("nlp-bb", time.perf_counter() - t,
                   dict(m_f_kg=final.m_f * problem.spacecraft.m0_kg, nfev=ob.nfev)))
    log(f"nlp-bb: m_f {final.m_f * problem.spacecraft.m0_kg:.4f} kg, "
        f"{stages[-1][1]:.2f} s")
    return TransferSolution(final.chi, final.res, grad, stages,
                            [(c[0], list(map(float, c[1]))) for c in cands[: opts.top_k]])
