"""Free-epoch optimisation of a departure -> rendezvous leg (paper 001 sections 3.1, 4.1).

The parametric NLP over chi = (t0 [MJD2000], TOF [days]) maximises m_f, with the fixed-epoch
TPBVP (leg_route.solve_leg, warm-started along the way) solved inside. Its gradient comes
from the costates (no extra solves), with J = m0 - m_f in kg, H in kg/s:

    dJ/dt0 = -H(t0) + lambda(t0).[v_dep(t0); a_dep(t0)]
    dJ/dtf =  H(tf) - lambda(tf).[v_arr(tf); a_arr(tf)]

so dm_f/dt0|TOF = -(dJ/dt0 + dJ/dtf) and dm_f/dTOF = -dJ/dtf (per second; x 86400 per day).
The v_inf direction needs no NLP variable: transversality puts it along -lambda_v(t0).
SLSQP (scipy) with these gradients.

cheap_models(): the energy-optimal m_f (one Newton solve from zero costates per point) as a
model for a global first stage over chi, compared with the fuel-optimal m_f on a grid.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from orbit_opt.constants import DAY_S
from orbit_opt.ephemeris import body_state
from orbit_opt.interplanetary.leg_route import (
    LegSolution,
    TwoBodyRouteOptions,
    energy_mass,
    energy_solve,
    solve_leg,
)
from orbit_opt.interplanetary.problem import InterplanetaryProblem


@dataclass
class EpochPoint:
    """One solved (t0, TOF) with m_f and its gradient.

    Parameters
    ----------
    t0_mjd2000, tof_days : float
        The point, chi of the module docstring: departure epoch [MJD2000, TDB] and TOF [d].
    m_f_kg : float
        Final mass [kg] (NaN if not converged).
    dmf_dt0_kg_day : float
        dm_f/dt0 at fixed TOF [kg/d] (NaN if not converged).
    dmf_dtof_kg_day : float
        dm_f/dTOF at fixed t0 [kg/d].
    solution : LegSolution
        The leg's solution.
    warm : bool
        Solved from the previous point's costates.
    """
    t0_mjd2000: float
    tof_days: float
    m_f_kg: float
    dmf_dt0_kg_day: float       # at fixed TOF
    dmf_dtof_kg_day: float      # at fixed t0
    solution: LegSolution
    warm: bool                  # solved from the previous point's costates


def epoch_gradient(problem: InterplanetaryProblem, t0: float, tof: float,
                   sol: LegSolution) -> tuple[float, float]:
    """(dm_f/dt0 at fixed TOF, dm_f/dTOF) [kg/day] from the costates of a converged leg.

    The formulas of the module docstring, with the bodies' velocity and acceleration from the
    ephemeris.

    Parameters
    ----------
    problem : InterplanetaryProblem
        The departure -> rendezvous problem.
    t0 : float
        Departure epoch [MJD2000].
    tof : float
        Time of flight [d].
    sol : LegSolution
        The converged leg at (t0, tof): lambda0, lambda_f [kg/km, kg s/km, -], H [kg/s].

    Returns
    -------
    dmf_dt0 : float
        dm_f/dt0 at fixed TOF [kg/d].
    dmf_dtof : float
        dm_f/dTOF at fixed t0 [kg/d].
    """
    dep, arr = problem.nodes[0].body, problem.nodes[-1].body
    _, v0, a0 = body_state(dep, t0)
    _, vf, af = body_state(arr, t0 + tof)
    l0, lf = sol.lambda0, sol.lambda_f
    dJ_dt0 = -sol.h0_kg_s + l0[0:3] @ v0 + l0[3:6] @ a0
    dJ_dtf = sol.hf_kg_s - (lf[0:3] @ vf + lf[3:6] @ af)
    return -(dJ_dt0 + dJ_dtf) * DAY_S, -dJ_dtf * DAY_S


class EpochEvaluator:
    """m_f(t0, TOF) with gradients, tracking the family: each solve warm-starts from the
    last converged one (docs/model-facts.md#continuation-traps: tracking converges where
    restarts from scratch stall).

    Parameters
    ----------
    problem : InterplanetaryProblem
        The departure -> rendezvous problem.
    opts : TwoBodyRouteOptions, optional
        The leg route's settings.
    """

    def __init__(self, problem: InterplanetaryProblem, opts: TwoBodyRouteOptions = TwoBodyRouteOptions()):
        self.problem = problem
        self.opts = opts
        self.last: LegSolution | None = None
        self.evaluations = 0
        self.history: list = []

    def solve(self, t0: float, tof: float, warm: bool = True) -> EpochPoint:
        """The leg at (t0, TOF): warm bang-bang from the last converged solution (then with the
        smoothing resumed at its top p), else the full route from scratch.

        Parameters
        ----------
        t0 : float
            Departure epoch [MJD2000].
        tof : float
            Time of flight [d].
        warm : bool, optional
            Try the warm start first.

        Returns
        -------
        EpochPoint
            m_f and its gradient (NaN if not converged); also appended to history.
        """
        self.evaluations += 1
        lp = self.problem.leg_problem(t0, tof)
        sol, used_warm = None, False
        if warm and self.last is not None and self.last.converged and self.last.law == "bang_bang":
            s = solve_leg(lp, self.opts, fuel_z0=self.last.z)
            if not s.converged:
                # a short arc was born or died (rho ~ 0 over a long stretch): resume the
                # smoothing at the top p from the same start, then bang-bang again
                s = solve_leg(lp, self.opts, fuel_z0=self.last.z,
                              p_start=self.opts.p_max)
            if s.converged and s.law == "bang_bang":
                sol, used_warm = s, True
        if sol is None:
            sol = solve_leg(lp, self.opts)
        if sol.converged:
            self.last = sol
            g0, gt = epoch_gradient(self.problem, t0, tof, sol)
        else:
            g0 = gt = math.nan
        pt = EpochPoint(t0, tof, sol.m_f_kg, g0, gt, sol, used_warm)
        self.history.append(pt)
        return pt


@dataclass
class FreeEpochResult:
    """The result of optimise.

    Parameters
    ----------
    t0_mjd2000 : float
        The optimal departure epoch [MJD2000].
    tof_days : float
        The optimal time of flight [d].
    m_f_kg : float
        Its final mass [kg].
    gradient_kg_day : tuple (float, float)
        (dm_f/dt0, dm_f/dTOF) there [kg/d].
    point : EpochPoint
        The solved point.
    nit : int
        SLSQP iterations.
    evaluations : int
        The evaluator's solves so far.
    wall_s : float
        Wall time [s].
    message : str
        SLSQP's message.
    """
    t0_mjd2000: float
    tof_days: float
    m_f_kg: float
    gradient_kg_day: tuple
    point: EpochPoint
    nit: int
    evaluations: int
    wall_s: float
    message: str


def optimise(problem: InterplanetaryProblem, t0_guess: float, tof_guess: float,
             opts: TwoBodyRouteOptions = TwoBodyRouteOptions(), evaluator: EpochEvaluator | None = None,
             maxiter: int = 40) -> FreeEpochResult:
    """SLSQP over (t0, TOF) within the problem's bounds, maximising m_f.

    Parameters
    ----------
    problem : InterplanetaryProblem
        The departure -> rendezvous problem.
    t0_guess : float
        Start epoch [MJD2000].
    tof_guess : float
        Start time of flight [d].
    opts : TwoBodyRouteOptions, optional
        The leg route's settings.
    evaluator : EpochEvaluator, optional
        One that already tracks a family.
    maxiter : int, optional
        SLSQP iterations.

    Returns
    -------
    FreeEpochResult
        The optimum and how SLSQP ended (a failed point costs 1e3, so the line search backs
        off).
    """
    ev = evaluator or EpochEvaluator(problem, opts)
    t_start = time.perf_counter()
    cache = {}
    scale_kg = 1.0

    def point(x):
        key = (float(x[0]), float(x[1]))
        if key not in cache:
            cache[key] = ev.solve(*key)
        return cache[key]

    def fun(x):
        p = point(x)
        if not p.solution.converged:
            return 1e3
        return -p.m_f_kg / scale_kg

    def jac(x):
        p = point(x)
        if not p.solution.converged:
            return np.zeros(2)
        return -np.array([p.dmf_dt0_kg_day, p.dmf_dtof_kg_day]) / scale_kg

    bounds = [tuple(problem.t0_bounds_mjd2000), tuple(problem.tof_bounds_days[0])]
    res = minimize(fun, np.array([t0_guess, tof_guess]), jac=jac, method="SLSQP",
                   bounds=bounds, options={"maxiter": maxiter, "ftol": 1e-10})
    p = point(res.x)
    return FreeEpochResult(float(res.x[0]), float(res.x[1]), p.m_f_kg,
                           (p.dmf_dt0_kg_day, p.dmf_dtof_kg_day), p, int(res.nit),
                           ev.evaluations, time.perf_counter() - t_start, str(res.message))


@dataclass
class RankingReport:
    """cheap_models' comparison of the energy model with the fuel-optimal m_f on a grid.

    Parameters
    ----------
    grid : list of (float, float)
        (t0 [MJD2000], TOF [d]) per point.
    energy_m_f_kg : array
        Energy-optimal m_f per point [kg] (NaN: not converged).
    fuel_m_f_kg : array
        Fuel-optimal m_f per point [kg].
    spearman : float
        Rank correlation energy vs fuel (NaN with fewer than three points).
    best_fuel_index : int
        The point with the highest fuel-optimal m_f.
    energy_rank_of_best_fuel : int
        Its rank by the energy model (0 = the energy model also ranks it first).
    wall_energy_s : float
        Wall time of the energy solves [s].
    wall_fuel_s : float
        Wall time of the fuel solves [s].
    """
    grid: list                         # (t0, tof)
    energy_m_f_kg: np.ndarray
    fuel_m_f_kg: np.ndarray
    spearman: float                    # rank correlation energy vs fuel
    best_fuel_index: int
    energy_rank_of_best_fuel: int      # 0 = the energy model also ranks it first
    wall_energy_s: float
    wall_fuel_s: float


def cheap_models(problem: InterplanetaryProblem, t0_values, tof_values,
                 opts: TwoBodyRouteOptions = TwoBodyRouteOptions()) -> RankingReport:
    """Energy-optimal m_f against the fuel-optimal m_f over a grid of chi (each fuel point
    warm-started along a TOF column: tracking, as docs/model-facts.md#continuation-traps
    advises).

    Parameters
    ----------
    problem : InterplanetaryProblem
        The departure -> rendezvous problem.
    t0_values : iterable of float
        Departure epochs [MJD2000].
    tof_values : iterable of float
        Times of flight [d], the inner loop.
    opts : TwoBodyRouteOptions, optional
        The leg route's settings.

    Returns
    -------
    RankingReport
        Both masses per grid point and the ranking statistics.
    """
    grid, e_mf, f_mf = [], [], []
    we = wf = 0.0
    for t0 in t0_values:
        ev = EpochEvaluator(problem, opts)
        for tof in tof_values:
            lp = problem.leg_problem(t0, tof)
            t = time.perf_counter()
            e = energy_solve(lp)
            e_mf.append(energy_mass(lp, e.z) if e.converged else math.nan)
            we += time.perf_counter() - t
            t = time.perf_counter()
            f_mf.append(ev.solve(t0, tof).m_f_kg)
            wf += time.perf_counter() - t
            grid.append((float(t0), float(tof)))
    e_mf, f_mf = np.array(e_mf), np.array(f_mf)
    ok = np.isfinite(e_mf) & np.isfinite(f_mf)
    from scipy.stats import spearmanr  # lazy: scipy.stats costs ~0.4 s of every node's start
    rho = float(spearmanr(e_mf[ok], f_mf[ok]).statistic) if ok.sum() > 2 else math.nan
    ib = int(np.nanargmax(np.where(ok, f_mf, -np.inf)))
    order = np.argsort(-np.where(ok, e_mf, -np.inf))
    return RankingReport(grid, e_mf, f_mf, rho, ib, int(np.nonzero(order == ib)[0][0]), we, wf)
