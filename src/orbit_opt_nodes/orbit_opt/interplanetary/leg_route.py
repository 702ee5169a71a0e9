"""The paper's route for one leg at fixed epochs (paper 001 sections 3.2-3.4).

1. Energy-optimal problem (eqs. 25-29) from zero costates (the paper: "convergence was always
   achieved using lambda_r = lambda_v = 0 ... as long as multi-revolution transfers are not
   considered"): first with the v_inf direction along the body's velocity (there is no primer
   yet at zero costates), then with the transversality direction -lambda_v(t0)/|lambda_v(t0)|.
   A caller may pass other energy costates (multi-revolution legs need them).
2. Fuel start k * [lambda_r, lambda_v]_energy, lambda_m0 (shooting/smoothing.fuel_starts),
   ranked by the residual at the first continuation step; Newton on the best few.
3. Smoothing continuation (eq. 30), p = 2, 4, .. p_max, warm-started; a failed step is
   refined (geometric midpoint) down to a ratio floor (shooting/smoothing.continue_smoothing,
   the loop every dynamics uses).
4. Exact bang-bang (eq. 12) with switching events, started from the highest p that converged.

Every stage is logged (StageRecord: p, m_f, residual, wall time, throttle samples) so a caller
can publish progress or draw the paper's Fig. 3.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from orbit_opt.interplanetary.leg_shooting import LegProblem, Shooter, ShootResult
from orbit_opt.shooting import smoothing
from orbit_opt.shooting.smoothing import RouteOptions


@dataclass(frozen=True)
class TwoBodyRouteOptions(RouteOptions):
    """The two-body leg route's (solve_leg) and the chain route's (chain_route) settings:
    shooting.smoothing.RouteOptions, plus

    Parameters
    ----------
    smoothing : str, optional
        The smoothed law of eq. 30: "fuel_exp" or "fuel_atan".
    samples : int, optional
        Throttle samples per stage (StageRecord).
    bang_bang : bool, optional
        End with the exact bang-bang solve (eq. 12).
    """
    smoothing: str = "fuel_exp"            # or "fuel_atan" (eq. 30)
    samples: int = 241                     # throttle samples per stage
    bang_bang: bool = True


@dataclass
class StageRecord:
    """One stage of a route, for progress and the paper's Fig. 3.

    Parameters
    ----------
    stage : str
        "energy" | "start" | "smooth" | "bang_bang".
    p : float or None
        The smoothing parameter (eq. 30; None for energy and bang-bang).
    converged : bool
        Whether the stage's solve converged.
    m_f_kg : float
        Final mass [kg].
    residual : float
        Residual norm (internal units).
    wall_s : float
        Wall time [s].
    nfev : int
        Residual evaluations.
    t_s : array or None, optional
        Sample times from t0 [s].
    u : array or None, optional
        Throttle samples (energy: m |a_c| / T_max, may exceed 1).
    """
    stage: str               # "energy" | "start" | "smooth" | "bang_bang"
    p: float | None
    converged: bool
    m_f_kg: float
    residual: float
    wall_s: float
    nfev: int
    t_s: np.ndarray | None = None     # sample times from t0 [s]
    u: np.ndarray | None = None       # throttle samples (energy: m |a_c| / T_max, may exceed 1)


@dataclass
class LegSolution:
    """A leg's solution in physical units (km, km/s, kg, s).

    Parameters
    ----------
    converged : bool
        Whether the final solve converged.
    law : str
        Law of the final solution ("bang_bang", "fuel_exp", ...; "none" on failure).
    p : float or None
        Its continuation parameter (None for bang-bang/energy).
    m_f_kg : float
        Final mass [kg].
    x0 : array (7,)
        [r km, v km/s, m kg] at t0.
    lambda0 : array (7,)
        [lambda_r kg/km, lambda_v kg s/km, lambda_m] at t0 (J in kg).
    lambda_f : array (7,)
        The same at tf.
    switch_times_s : list of float
        From t0 [s] (bang-bang).
    residual_norm : float
        Final residual norm (internal units).
    h0_kg_s : float
        H(t0) in cost units [kg/s] (free-epoch gradients).
    hf_kg_s : float
        H(tf) [kg/s].
    z : array
        Internal unknowns (warm starts).
    p_max : float or None
        Highest smoothing p that converged.
    energy_z : array or None
        The energy solution's unknowns.
    energy_m_f_kg : float or None
        The energy solution's final mass [kg].
    stages : list, optional
        StageRecord per stage.
    """
    converged: bool
    law: str                          # law of the final solution
    p: float | None                   # its continuation parameter (None for bang-bang/energy)
    m_f_kg: float
    x0: np.ndarray                    # [r km, v km/s, m kg] at t0
    lambda0: np.ndarray               # [lambda_r kg/km, lambda_v kg s/km, lambda_m]
    lambda_f: np.ndarray
    switch_times_s: list              # from t0 (bang-bang)
    residual_norm: float
    h0_kg_s: float                    # H(t0) in cost units (free-epoch gradients)
    hf_kg_s: float
    z: np.ndarray                     # internal unknowns (warm starts)
    p_max: float | None               # highest smoothing p that converged
    energy_z: np.ndarray | None
    energy_m_f_kg: float | None
    stages: list = field(default_factory=list)


def _sample(shooter: Shooter, z, n: int):
    tg = np.linspace(0.0, shooter.tf, n)
    F, pr = shooter.residual(z, t_grid=tg)
    return tg * shooter.sc.tu_s, pr.u_grid, pr


def energy_solve(problem: LegProblem, z0=None, ftol: float = 1e-10) -> ShootResult:
    """Energy-optimal leg; from zero costates unless z0 (6) is given.

    From zero costates with v_inf0 > 0 in a free direction, a first solve takes the body's
    velocity as the direction (no primer yet), then the transversality direction
    -lambda_v(t0) (eqs. 25-29).

    Parameters
    ----------
    problem : LegProblem
        The leg.
    z0 : array (6,), optional
        Energy costates to start from (internal units).
    ftol : float, optional
        The shooter's residual tolerance.

    Returns
    -------
    ShootResult
        The energy solve (z, converged, residual_norm, nfev).
    """
    sh = Shooter(problem, "energy", ftol=ftol)
    if z0 is None:
        if problem.vinf0_direction is None and problem.vinf0_km_s > 0:
            sh.direction = sh.vb0
            first = sh.solve(np.zeros(6), max_nfev=100)
            sh.direction = None
            z0 = first.z if first.converged else np.zeros(6)
        else:
            z0 = np.zeros(6)
    return sh.solve(z0, max_nfev=100)


def energy_mass(problem: LegProblem, z) -> float:
    """m_f of the energy solution: m' = -m |a_c| / c along it (rocket equation).

    Parameters
    ----------
    problem : LegProblem
        The leg.
    z : array (6,)
        The energy solution's unknowns (internal units).

    Returns
    -------
    float
        m_f [kg].
    """
    sh = Shooter(problem, "energy_mass")
    pr = sh.propagator.propagate(sh.initial_state(z), sh.tf)
    return float(pr.y[6] * problem.m0_kg)


def fuel_starts(problem: LegProblem, z_energy, opts: TwoBodyRouteOptions, p_first: float):
    """Ranked fuel starts k * z_energy (+ lambda_m0): [(residual norm, z7), ...].

    Parameters
    ----------
    problem : LegProblem
        The leg.
    z_energy : array (6,)
        The energy solution's unknowns.
    opts : RouteOptions
        lambda_m0_values, scale_factors, smoothing, ftol.
    p_first : float
        The first smoothing parameter, where the starts are ranked.

    Returns
    -------
    list of (float, array (7,))
        (residual norm at p_first, start), best first.
    """
    sh = Shooter(problem, opts.smoothing, p=p_first, ftol=opts.ftol)
    return smoothing.fuel_starts(
        lambda k, lm0: np.concatenate([k * np.asarray(z_energy[:6]), [lm0]]),
        lambda z: smoothing.ranked_norm(*_residual_ok(sh, z)),
        opts.lambda_m0_values, opts.scale_factors, sh.c, sh.thrust)


def _residual_ok(sh: Shooter, z):
    F, pr = sh.residual(z)
    return F, pr.ok


def logged_steps(sh, sample, mass, log):
    """(step, on_step) for smoothing.continue_smoothing on a shooter with set_p(p) and
    solve(z) (a leg's Shooter or a chain's MultiShooter): every converged step is logged as a
    "smooth" StageRecord with its throttle samples (sample(z) -> (t_s, u)) and m_f
    (mass(result) kg).

    Parameters
    ----------
    sh : Shooter or MultiShooter
        The smoothed-law shooter.
    sample : callable
        sample(z) -> (t_s [s], u).
    mass : callable
        mass(result) -> m_f [kg].
    log : callable
        log(StageRecord).

    Returns
    -------
    step : callable
        step(z, p) -> (converged, z_new, info).
    on_step : callable
        on_step(p, info).
    """
    def step(z, p):
        t = time.perf_counter()
        sh.set_p(p)
        r = sh.solve(z)
        return r.converged, r.z, (r, t)

    def on_step(p, info):
        r, t = info
        ts, u = sample(r.z)
        log(StageRecord("smooth", p, True, mass(r), r.residual_norm, time.perf_counter() - t,
                        r.nfev, ts, u))
    return step, on_step


def warm_start(fuel_z0, p_start, p_list):
    """A route resumed from a fuel start fuel_z0 (tracking along a family): (z, p_done None,
    the targets of p_list from p_start on; none without p_start: bang-bang from fuel_z0)."""
    return (np.asarray(fuel_z0, float), None,
            [] if p_start is None else [p for p in p_list if p >= p_start])


def start_stage(starts, sh, mass, p_first: float, opts: TwoBodyRouteOptions, log, t0: float):
    """Newton (sh.solve, a leg's or a chain's shooter at p_first) on the best-ranked fuel
    starts, logged as the "start" StageRecord (mass(result) kg; wall time from t0 [s]).

    Returns
    -------
    ShootResult or None
        The first converged solve (smoothing.first_converged), None if none converged.
    """
    best = smoothing.first_converged(starts, sh.solve, opts.newton_tries)
    log(StageRecord("start", p_first, best is not None, mass(best) if best else np.nan,
                    best.residual_norm if best else starts[0][0], time.perf_counter() - t0,
                    len(starts)))
    return best


def walk_then_bang_bang(step, on_step, z, p_done, p_targets, opts: TwoBodyRouteOptions,
                        make_bang_bang, solve_kw: dict | None = None):
    """The smoothing walk (shooting.smoothing) from (z, p_done) through p_targets, then, with
    opts.bang_bang, the exact bang-bang solve from its end by make_bang_bang() (a leg's or a
    chain's shooter): (z, p_done, (bang-bang shooter, its result, wall s) or None).

    Parameters
    ----------
    step, on_step : callable
        logged_steps' pair.
    z : array
        The unknowns at p_done.
    p_done : float or None
        The p that z solves (eq. 30; None: a start that solves none).
    p_targets : list of float
        Ascending target values of p.
    opts : RouteOptions
        min_step_ratio and bang_bang.
    make_bang_bang : callable
        make_bang_bang() -> a bang-bang shooter with solve(z).
    solve_kw : dict, optional
        Keywords of that solve (e.g. a chain's max_nfev).

    Returns
    -------
    z : array
        The smoothed unknowns the walk ended with (bang-bang was solved from them).
    p_done : float or None
        Their p.
    bang : tuple or None
        (bang-bang shooter, its result, wall time [s]); None without opts.bang_bang.
    """
    if not opts.bang_bang:
        z, p_done = smoothing.continue_smoothing(step, z, p_done, p_targets,
                                                 opts.min_step_ratio, on_step,
                                                 regrow=opts.regrow)
        return z, p_done, None

    def solve_bang_bang(zs):
        t = time.perf_counter()
        bb = make_bang_bang()
        return bb, bb.solve(zs, **(solve_kw or {})), time.perf_counter() - t

    bang, z, p_done = smoothing.walk_to_bang_bang(
        step, z, p_done, p_targets, opts.min_step_ratio, solve_bang_bang, on_step,
        opts.regrow, opts.bang_bang_from, converged=lambda tried: tried[1].converged)
    return z, p_done, bang


def _mass(shooter: Shooter, res: ShootResult) -> float:
    return float(res.propagation.y[6] * shooter.problem.m0_kg) if res.propagation else np.nan


def solve_leg(problem: LegProblem, opts: TwoBodyRouteOptions = TwoBodyRouteOptions(), energy_z0=None,
              fuel_z0=None, p_start: float | None = None, on_stage=None) -> LegSolution:
    """Energy -> start search -> smoothing continuation -> bang-bang for one leg.

    energy_z0: energy costates to start from (default zeros). fuel_z0: a fuel start (7) that
    skips the energy stage and the start search (warm start along a family); with p_start
    the smoothing continuation resumes there (p_start, 2 p_start, .. p_max) before the
    bang-bang solve, otherwise the bang-bang solve starts from fuel_z0 directly.
    on_stage(StageRecord) is called after every stage (progress publishing).

    Parameters
    ----------
    problem : LegProblem
        The leg at fixed epochs.
    opts : RouteOptions, optional
        The route's settings.
    energy_z0 : array (6,), optional
        Energy costates to start from (internal units).
    fuel_z0 : array (7,), optional
        A fuel start (internal units).
    p_start : float, optional
        With fuel_z0: resume the smoothing continuation at this p.
    on_stage : callable, optional
        on_stage(StageRecord) after every stage.

    Returns
    -------
    LegSolution
        The bang-bang solution if it converged (or with fuel_z0), else the smoothed one at
        the highest p reached; converged False when the energy or start stage failed.
    """
    stages = []

    def log(rec):
        stages.append(rec)
        if on_stage is not None:
            on_stage(rec)

    energy_z, energy_mf = None, None
    p_list = smoothing.doubling(1.0, opts.p_max)
    if fuel_z0 is None:
        t = time.perf_counter()
        e = energy_solve(problem, energy_z0, opts.ftol)
        energy_z = e.z
        energy_mf = energy_mass(problem, e.z) if e.converged else np.nan
        she = Shooter(problem, "energy")
        ts, u, _ = _sample(she, e.z, opts.samples)
        log(StageRecord("energy", None, e.converged, energy_mf, e.residual_norm,
                        time.perf_counter() - t, e.nfev, ts, u))
        if not e.converged:
            return _failed(problem, e, stages, energy_z, energy_mf)
        t = time.perf_counter()
        starts = fuel_starts(problem, e.z, opts, p_list[0])
        sh = Shooter(problem, opts.smoothing, p=p_list[0], ftol=opts.ftol)
        best = start_stage(starts, sh, lambda r: _mass(sh, r), p_list[0], opts, log, t)
        if best is None:
            return _failed(problem, sh.solve(starts[0][1]), stages, energy_z, energy_mf)
        z, p_done = best.z, p_list[0]
        ts, u, _ = _sample(sh, z, opts.samples)
        log(StageRecord("smooth", p_done, True, _mass(sh, best), best.residual_norm, 0.0,
                        best.nfev, ts, u))
        p_targets = p_list[1:]
    else:
        z, p_done, p_targets = warm_start(fuel_z0, p_start, p_list)
        sh = Shooter(problem, opts.smoothing, ftol=opts.ftol)

    # smoothing continuation with step refinement
    step, on_step = logged_steps(sh, lambda z: _sample(sh, z, opts.samples)[:2],
                                 lambda r: _mass(sh, r), log)
    z, p_done, bang = walk_then_bang_bang(
        step, on_step, z, p_done, p_targets, opts,
        lambda: Shooter(problem, "bang_bang", ftol=opts.ftol))
    if bang is not None:
        bb, r, wall = bang
        ts, u, _ = _sample(bb, r.z, opts.samples)
        log(StageRecord("bang_bang", None, r.converged, _mass(bb, r), r.residual_norm, wall,
                        r.nfev, ts, u))
        if r.converged or fuel_z0 is not None:
            return _solution(bb, r, stages, p_done, energy_z, energy_mf)
        # bang-bang failed: report the smoothed solution
    final_law, final_p = opts.smoothing, p_done
    sh.set_p(final_p if final_p else 1.0)
    r = sh.solve(z)
    return _solution(sh, r, stages, p_done, energy_z, energy_mf, law=final_law, p=final_p)


def _solution(sh: Shooter, r: ShootResult, stages, p_max, energy_z, energy_mf, law=None,
              p=None) -> LegSolution:
    sc = sh.sc
    y0 = sh.initial_state(r.z)
    yf = r.propagation.y
    h0 = sh.propagator.diagnostics(y0)[0]
    hf = sh.propagator.diagnostics(yf)[0]
    return LegSolution(
        converged=r.converged, law=law or sh.law, p=p, m_f_kg=float(yf[6] * sc.mass_kg),
        x0=sc.state_to_physical(y0[:7]), lambda0=sc.costate_to_physical(y0[7:]),
        lambda_f=sc.costate_to_physical(yf[7:]),
        switch_times_s=[t * sc.tu_s for t in r.propagation.switch_times],
        residual_norm=r.residual_norm, h0_kg_s=sc.hamiltonian_to_physical(h0),
        hf_kg_s=sc.hamiltonian_to_physical(hf), z=r.z, p_max=p_max, energy_z=energy_z,
        energy_m_f_kg=energy_mf, stages=stages)


def _failed(problem, r: ShootResult, stages, energy_z, energy_mf) -> LegSolution:
    nan3 = np.full(7, np.nan)
    return LegSolution(False, "none", None, np.nan, nan3, nan3, nan3, [], r.residual_norm,
                       np.nan, np.nan, r.z, None, energy_z, energy_mf, stages)
