"""The paper's route over a whole chain at fixed epochs (paper 001 sections 3.2-3.4).

Same stages as route.solve_leg, on the multiple-shooting system of multishoot.py:

0. Leg-wise initialisation (energy): each leg alone, from zero costates, between the state
   guesses of its end nodes (free points: a low-fidelity guess supplied by the caller;
   flyby / gravity-assist velocities: the previous leg's arrival, solved in sequence with a
   free arrival velocity). Legs are shorter than a revolution, which is what the paper's
   "zero costates converge unless multi-revolution" needs; the energy costates of the legs
   and the guessed node states then start the full energy multiple shooting.
1. Energy-optimal chain (eqs. 25-29), all nodes coupled (Newton; a Newton homotopy from the
   leg-wise start if that fails).
2. Fuel start: k * (energy costates) at every node, masses from the rocket equation along
   the energy solution, lambda_m at node i from (1 - lambda_m) m = const along thrust arcs
   (rho ~ 0 there gives d lambda_m / dt = -(T/(m c)) (1 - lambda_m) = (1 - lambda_m) dm/dt / m)
   for a few lambda_m0 (one of them 1 - m_f/m0 of the energy solution); ranked by residual.
3. Smoothing continuation p = 2^k with refinement (shooting/smoothing.py, the loop every
   dynamics uses); 4. bang-bang from the highest p.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from orbit_opt.interplanetary.chain_shooting import (
    ChainNode,
    ChainProblem,
    ChainResult,
    MultiShooter,
)
from orbit_opt.interplanetary.guess import mee_to_rv, rv_to_mee
from orbit_opt.interplanetary.leg_route import (
    StageRecord,
    TwoBodyRouteOptions,
    logged_steps,
    start_stage,
    walk_then_bang_bang,
    warm_start,
)
from orbit_opt.shooting import smoothing


BANG_BANG_NFEV = 300    # Newton evaluations of the exact solve after the smoothing walk


@dataclass
class ChainSolution:
    converged: bool
    law: str
    p: float | None
    m_f_kg: float
    residual_norm: float
    z: np.ndarray
    legs: list                  # per leg: dict (physical), see _legs
    switch_times_s: list        # absolute [s], same origin as the nodes' t_s
    p_max: float | None
    energy_z: np.ndarray | None
    energy_m_f_kg: float | None
    stages: list = field(default_factory=list)
    node_index: tuple | None = None   # z's chain has free-point cuts: where the nodes are


def _leg_records(ms: MultiShooter, res: ChainResult) -> list:
    sc, pb = ms.sc, ms.problem
    out = []
    for k, (y0, pr) in enumerate(zip(res.starts, res.legs)):
        h0 = ms.prop.diagnostics(y0)[0]
        hf = ms.prop.diagnostics(pr.y)[0]
        t0 = pb.leg_start_s(k)
        out.append({
            "t0_s": t0, "t1_s": pb.nodes[k + 1].t_s,
            "x0": sc.state_to_physical(y0[:7]), "lambda0": sc.costate_to_physical(y0[7:]),
            "xf": sc.state_to_physical(pr.y[:7]), "lambda_f": sc.costate_to_physical(pr.y[7:]),
            "h0_kg_s": sc.hamiltonian_to_physical(h0), "hf_kg_s": sc.hamiltonian_to_physical(hf),
            "switch_times_s": [t0 + t * sc.tu_s for t in pr.switch_times],
        })
    return out


def _solution(ms: MultiShooter, res: ChainResult, stages, p_max, energy_z, energy_mf,
              law=None, p=None) -> ChainSolution:
    legs = _leg_records(ms, res)
    if ms.energy:
        mf = energy_mass_chain(ms.problem, res.z)[-1] * ms.problem.m0_kg
    else:
        mf = ms.m_f(res)
    return ChainSolution(res.converged, law or ms.law, p, float(mf), res.residual_norm, res.z,
                         legs, [t for lg in legs for t in lg["switch_times_s"]], p_max,
                         energy_z, energy_mf, stages)


# --- energy ------------------------------------------------------------------------------------

def _pi_from(ms: MultiShooter, j: int, y_minus, v_plus):
    _, _, dgm, _ = ms._ga_terms(j, y_minus[3:6], v_plus)
    pi, *_ = np.linalg.lstsq(dgm.T, y_minus[10:13], rcond=None)
    return pi


def _free_direction_energy(ms: MultiShooter) -> ChainResult:
    """Energy leg with |v_inf| given and a free direction (u = -lambda_v/|lambda_v|).

    Zero costates give no direction, and a near-ballistic optimum (small lambda_v) makes the
    transversality direction ill-conditioned, so Newton is started from several fixed
    directions (+-v_b, +-r_b, +-h_b) solved first with that direction frozen; the converged
    free-direction solution of least energy (largest rocket-equation mass) is kept."""
    vb, rb = ms.vb[0], ms.rb[0]
    hb = np.cross(rb, vb)
    best, best_m, fallback = None, -np.inf, None
    sl = ms.layout[0][2]
    for d in (vb, -vb, rb, -rb, hb, -hb):
        z1 = np.zeros(ms.n)
        if "ang" in sl:      # lambda_v(t0) = -nu u(angles): start on the direction, nu = 0
            z1[sl["ang"]] = ms.angles_of(d)
        else:
            ms.direction_override = d / np.linalg.norm(d)
            r1 = ms.solve(z1, max_nfev=100)
            ms.direction_override = None
            if not r1.converged:
                continue
            z1 = r1.z
        r = ms.solve(z1, max_nfev=100)
        if fallback is None or r.residual_norm < fallback.residual_norm:
            fallback = r
        if r.converged:
            m = energy_mass_chain(ms.problem, r.z)[-1]
            if m > best_m:
                best, best_m = r, m
    if best is not None:
        return best
    return fallback if fallback is not None else ms.solve(np.zeros(ms.n), max_nfev=100)


def legwise_energy(problem: ChainProblem, guesses: list, ftol: float = 1e-10):
    """Energy solve of each leg alone (see module doc). guesses[j]: {'r','v'} internal-unit
    state guess at node j (free points; flyby/GA 'v' optional). Returns (z, ok, per-leg
    residuals) for the energy MultiShooter of the whole chain."""
    E = MultiShooter(problem, "energy", ftol=ftol)
    nodes = problem.nodes
    L, V = E.sc.length_km, E.sc.vu_km_s
    vals = [dict() for _ in nodes]
    prev_end = None
    ok_all, norms = True, []
    for k in range(problem.n_legs):
        a, b = nodes[k], nodes[k + 1]
        if k == 0:
            start = a
        else:
            if a.type == "free_point":
                r, v = guesses[k]["r"], guesses[k]["v"]
            elif a.type == "rendezvous":
                r, v = E.rb_out[k], E.vb_out[k]
            else:     # flyby / gravity assist: from the body, with the arrival velocity
                r = E.rb[k]
                v = guesses[k].get("v") if guesses[k] and "v" in guesses[k] else prev_end[3:6]
            vals[k]["r"], vals[k]["v"] = r, v
            start = ChainNode("departure", problem.leg_start_s(k), tuple(r * L), tuple(v * V),
                              vinf_km_s=0.0)
        last = k == problem.n_legs - 1
        if last:
            end = b
        elif b.type == "free_point":
            end = ChainNode("rendezvous", b.t_s, tuple(guesses[k + 1]["r"] * L),
                            tuple(guesses[k + 1]["v"] * V))
        elif b.type == "rendezvous":
            end = ChainNode("rendezvous", b.t_s, b.r_km, b.v_km_s)
        else:
            end = ChainNode("flyby", b.t_s, b.r_km, b.v_km_s, vinf_km_s=None)
        leg = replace(problem, nodes=(start, end))
        ms = MultiShooter(leg, "energy", ftol=ftol)
        if k == 0 and start.vinf_km_s and start.vinf_direction is None:
            r = _free_direction_energy(ms)
        else:
            r = ms.solve(np.zeros(ms.n), max_nfev=100)
        ok_all &= r.converged
        norms.append(r.residual_norm)
        bk = ms.block(r.z, 0)
        vals[k].update(bk)
        prev_end = r.legs[0].y
        if not last and b.type == "gravity_assist":
            vals[k + 1]["pi"] = np.zeros(2)
        if last and "nu" in ms.layout[1][2]:
            vals[k + 1]["nu"] = ms.block(r.z, 1)["nu"]
    z = E.pack(vals)
    for j, nd in enumerate(nodes[1:-1], 1):     # multipliers from the propagated '-' sides
        if nd.type == "gravity_assist":
            F, legs, _ = E.residual(z)
            vals[j]["pi"] = _pi_from(E, j, legs[j - 1].y, vals[j]["v"])
            z = E.pack(vals)
    return z, ok_all, norms


def _mee(r, v):
    return rv_to_mee(r, v, 1.0)


def target_homotopy_energy(problem: ChainProblem, revolutions: int | None = None,
                           ftol: float = 1e-10, first_step: float = 0.1,
                           min_step: float = 1e-3, on_step=None):
    """Energy chain by a homotopy on the final target (multi-revolution chains).

    s = 0: the target is the departure state coasted to t_f (zero costates solve it, free
    points on the coast arc); s -> 1: modified equinoctial elements move linearly to the
    target's, the longitude unwrapped by `revolutions` extra turns (default: the turn count
    closest to the average of the two orbits' mean motions). Only departure -> free points ->
    final rendezvous/flyby chains. Returns (ChainResult at s = 1 or the last s, s reached)."""
    if any(nd.type != "free_point" for nd in problem.nodes[1:-1]):
        raise ValueError("target homotopy needs interior free points only")
    E_free = MultiShooter(problem, "energy", ftol=ftol)
    free_dir = "ang" in E_free.layout[0][2]
    if free_dir:
        # homotopy at a frozen direction (along v_b: the zero-costate start), released below
        vb_dir = tuple(E_free.vb[0] / np.linalg.norm(E_free.vb[0]))
        problem_free = problem
        problem = replace(problem, nodes=(replace(problem.nodes[0], vinf_direction=vb_dir),)
                          + problem.nodes[1:])
    E = MultiShooter(problem, "energy", ftol=ftol)
    sc = E.sc
    L, V = sc.length_km, sc.vu_km_s
    z = np.zeros(E.n)
    # coast arc from the departure (zero costates: v_inf along the body velocity)
    vals = [dict() for _ in problem.nodes]
    y = E.start_state(0, z)
    for k in range(problem.n_legs):
        if k > 0:
            vals[k]["r"], vals[k]["v"] = y[0:3], y[3:6]
        y = E.propagate_leg(k, np.concatenate([y[:7], np.zeros(7)])).y
    z = E.pack(vals)
    ea, eb = _mee(y[0:3], y[3:6]), _mee(E.rb[-1], E.vb[-1])
    dL0 = (eb[5] - ea[5]) % (2.0 * math.pi)
    if revolutions is None:
        def n_of(e):
            return (1.0 - e[1] ** 2 - e[2] ** 2) ** 1.5 / e[0] ** 1.5
        extra = 0.5 * (n_of(eb) - n_of(ea)) * sum(E.dt)
        revolutions = int(round((extra - dL0) / (2.0 * math.pi)))
    dL = dL0 + 2.0 * math.pi * revolutions

    def shooter(s_):
        el = ea + s_ * (eb - ea)
        el[5] = ea[5] + s_ * dL
        r, v = mee_to_rv(el, 1.0)
        fin = replace(problem.nodes[-1], r_km=tuple(r * L), v_km_s=tuple(v * V))
        return MultiShooter(replace(problem, nodes=problem.nodes[:-1] + (fin,)), "energy",
                            ftol=ftol)

    s, ds, res = 0.0, first_step, None
    while s < 1.0:
        s_try = min(1.0, s + ds)
        r = shooter(s_try).solve(z, max_nfev=40)
        if r.converged:
            z, s, res = r.z, s_try, r
            if on_step is not None:
                on_step(s, r)
            ds = min(2.0 * ds, 0.25)
        else:
            ds *= 0.5
            if ds < min_step:
                break
    final = E.solve(z, max_nfev=40)
    if free_dir and final.converged:
        # release the direction: start from both transversality extremals (u = -+lambda_v)
        # and keep the converged one of least energy (largest rocket-equation mass)
        vals = E.unpack(final.z)
        y0 = E.start_state(0, final.z)
        best, best_m = None, -np.inf
        for sgn in (1.0, -1.0):
            v2 = list(vals)
            lv = y0[10:13]
            u = -sgn * lv / np.linalg.norm(lv) if np.linalg.norm(lv) > 0 else np.asarray(vb_dir)
            v2[0] = E_free.departure_block(y0[7:10], lv, u=u)
            v2[0]["nu"] = np.array([sgn * np.linalg.norm(lv)])
            r = E_free.solve(E_free.pack(v2), max_nfev=100)
            if r.converged:
                m = energy_mass_chain(problem_free, r.z)[-1]
                if m > best_m:
                    best, best_m = r, m
        final = best if best is not None else E_free.solve(E_free.pack(vals), max_nfev=40)
    return final, s, revolutions


def energy_mass_chain(problem: ChainProblem, z_energy) -> np.ndarray:
    """Mass (units of m0) at the start of every leg and at the end, along the energy chain:
    m' = -m |a_c| / c (rocket equation on the energy solution's acceleration)."""
    ms = MultiShooter(problem, "energy_mass")
    m = [1.0]
    for k in range(problem.n_legs):
        y0 = ms.start_state(k, z_energy)
        y0[6] = m[-1]
        pr = ms.propagate_leg(k, y0)
        m.append(float(pr.y[6]) if pr.ok else np.nan)
    return np.array(m)


def fuel_z_from_energy(problem: ChainProblem, z_energy, masses, lm0: float, kfac: float,
                       law: str = "fuel_exp") -> np.ndarray:
    """A fuel start from the energy chain (see module doc)."""
    E = MultiShooter(problem, "energy")
    Fms = MultiShooter(problem, law)
    vals = []
    for j, b in enumerate(E.unpack(z_energy)):
        d = {}
        mj = masses[min(j, len(masses) - 1)]
        for name, v in b.items():
            d[name] = v * kfac if name in ("lr", "lv", "pi", "nu") else v
        d["m"] = np.array([mj])
        d["lm"] = np.array([1.0 - (1.0 - lm0) / mj])
        vals.append(d)
    return Fms.pack(vals)


def fuel_starts_chain(problem: ChainProblem, z_energy, masses, opts: TwoBodyRouteOptions,
                      p_first: float):
    """Ranked fuel starts over the chain (shooting/smoothing.fuel_starts); lambda_m0 = 1 -
    m_f(energy) first."""
    sh = MultiShooter(problem, opts.smoothing, p=p_first, ftol=opts.ftol)
    lms = [1.0 - masses[-1]] + [v for v in opts.lambda_m0_values if abs(v - (1.0 - masses[-1])) > 1e-3]

    def norm(z):
        F, legs, _ = sh.residual(z)
        return smoothing.ranked_norm(F, all(p.ok for p in legs))

    return smoothing.fuel_starts(
        lambda k, lm0: fuel_z_from_energy(problem, z_energy, masses, lm0, k, opts.smoothing),
        norm, lms, opts.scale_factors, sh.c, sh.thrust)


def _sample(ms: MultiShooter, z, n: int):
    """Throttle samples over the whole chain: (t [s, absolute], u)."""
    pb = ms.problem
    ts, us = [], []
    total = sum(ms.dt)
    for k in range(ms.N):
        nk = max(3, int(round(n * ms.dt[k] / total)))
        tg = np.linspace(0.0, ms.dt[k], nk)
        pr = ms.propagate_leg(k, ms.start_state(k, z), t_grid=tg)
        ts.append(pb.leg_start_s(k) + tg * ms.sc.tu_s)
        us.append(pr.u_grid if pr.u_grid is not None else np.full(nk, np.nan))
    return np.concatenate(ts), np.concatenate(us)


def energy_chain(problem: ChainProblem, guesses: list | None = None, ftol: float = 1e-10,
                 energy_z0=None, energy_init: str = "legwise",
                 revolutions: int | None = None) -> tuple[MultiShooter, ChainResult]:
    """Stages 0-1 alone: the energy-optimal chain from its leg-wise start (the global stage's
    row model needs no more).

    Parameters
    ----------
    problem : ChainProblem
        The chain at fixed epochs.
    guesses : list, optional
        Per-node {'r','v'} internal-unit state guesses (free points), as in solve_chain.
    ftol : float, optional
        Newton's tolerance.
    energy_z0 : array, optional
        Energy unknowns to start from (else the energy_init start).
    energy_init : str, optional
        "legwise" or "target_homotopy" (solve_chain).
    revolutions : int, optional
        Extra turns of the target homotopy's guesses.

    Returns
    -------
    (MultiShooter, ChainResult)
        The energy shooter and its solve (converged tells).
    """
    E = MultiShooter(problem, "energy", ftol=ftol)
    if energy_z0 is not None:
        return E, E.solve(np.asarray(energy_z0, float), max_nfev=200)
    if energy_init == "target_homotopy":
        e, _, _ = target_homotopy_energy(problem, revolutions, ftol)
        return E, e
    z0, _, _ = legwise_energy(problem, guesses or [None] * len(problem.nodes), ftol)
    e = E.solve(z0, max_nfev=200)
    if not e.converged:
        # Newton homotopy from the leg-wise start (GTOC3: plain Newton drifts to the
        # degenerate |v_inf| -> 0 at a gravity assist, where the turn constraint is
        # singular, and stalls there)
        e = E.solve_homotopy(z0)
    return E, e


def solve_chain(problem: ChainProblem, guesses: list | None = None,
                opts: TwoBodyRouteOptions = TwoBodyRouteOptions(), energy_z0=None, fuel_z0=None,
                p_start: float | None = None, on_stage=None, energy_init: str = "legwise",
                revolutions: int | None = None) -> ChainSolution:
    """Energy -> fuel start -> smoothing continuation -> bang-bang over the chain.

    guesses: per-node {'r','v'} internal-unit state guesses (needed for free points unless
    energy_z0 is given). energy_z0: energy unknowns to start the coupled energy solve from.
    fuel_z0 (+ p_start): warm start that skips the energy stage (tracking along a family).
    energy_init: "legwise" (each leg from zero costates, then coupled) or "target_homotopy"
    (multi-revolution free-point chains; `revolutions` extra turns, default estimated)."""
    stages = []

    def log(rec):
        stages.append(rec)
        if on_stage is not None:
            on_stage(rec)

    p_list = smoothing.doubling(1.0, opts.p_max)
    energy_z = energy_mf = None
    if fuel_z0 is None:
        t = time.perf_counter()
        E, e = energy_chain(problem, guesses, opts.ftol, energy_z0, energy_init, revolutions)
        energy_z = e.z
        masses = energy_mass_chain(problem, e.z) if e.converged else None
        energy_mf = float(masses[-1] * problem.m0_kg) if masses is not None else np.nan
        ts, u = _sample(E, e.z, opts.samples)
        log(StageRecord("energy", None, e.converged, energy_mf, e.residual_norm,
                        time.perf_counter() - t, e.nfev, ts, u))
        if not e.converged:
            return _solution(E, e, stages, None, energy_z, energy_mf)
        t = time.perf_counter()
        starts = fuel_starts_chain(problem, e.z, masses, opts, p_list[0])
        sh = MultiShooter(problem, opts.smoothing, p=p_list[0], ftol=opts.ftol)
        best = start_stage(starts, sh, sh.m_f, p_list[0], opts, log, t)
        if best is None:
            return _solution(sh, sh.solve(starts[0][1]), stages, None, energy_z, energy_mf)
        z, p_done = best.z, p_list[0]
        ts, u = _sample(sh, z, opts.samples)
        log(StageRecord("smooth", p_done, True, sh.m_f(best), best.residual_norm, 0.0,
                        best.nfev, ts, u))
        p_targets = p_list[1:]
    else:
        z, p_done, p_targets = warm_start(fuel_z0, p_start, p_list)
        sh = MultiShooter(problem, opts.smoothing, ftol=opts.ftol)

    step, on_step = logged_steps(sh, lambda z: _sample(sh, z, opts.samples), sh.m_f, log)
    # the exact solve from the smoothed walk's end gets a longer Newton (its LM fallback
    # too, max_nfev // 2): it runs once per route (a cold NLP point is a route), and on a
    # GTOC3 row it converged at 300 evaluations where 60 stopped at 8e-5; a warm step along
    # a family (fuel_z0) keeps the short one, its failures are the NLP's cost
    z, p_done, bang = walk_then_bang_bang(
        step, on_step, z, p_done, p_targets, opts,
        lambda: MultiShooter(problem, "bang_bang", ftol=opts.ftol),
        {"max_nfev": BANG_BANG_NFEV} if fuel_z0 is None else None)
    if bang is not None:
        bb, r, wall = bang
        ts, u = _sample(bb, r.z, opts.samples)
        log(StageRecord("bang_bang", None, r.converged, bb.m_f(r), r.residual_norm, wall,
                        r.nfev, ts, u))
        if r.converged or fuel_z0 is not None:
            return _solution(bb, r, stages, p_done, energy_z, energy_mf)
    sh.set_p(p_done if p_done else 1.0)
    r = sh.solve(z)
    return _solution(sh, r, stages, p_done, energy_z, energy_mf, law=opts.smoothing, p=p_done)
