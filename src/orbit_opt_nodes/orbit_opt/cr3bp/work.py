"""Row and job kinds of paper 001's CR3BP problems (the contract: orbit_opt.kinds).

Rows carry chi and warm starts (the energy costates of the WARM_ROWS nearest rows the
strategy has already solved, zeros for none), so a row depends on its input alone and a batch
gives the same numbers however it is split over evaluators, while later rows start near a
solution instead of from scratch (as transfer.py's sequential global stage does). Measured on
L1 -> L2, 16 x 4 DE, seeds 1 and 2: with one warm start neither found a row of the
low-utilisation branch; with two, both did (996.5 and 997.6 kg after the route).
"""
from __future__ import annotations

import hashlib
import math
import time

import numpy as np

from orbit_opt.cr3bp import store, tof_walk
from orbit_opt.cr3bp.act import act_to_costates
from orbit_opt.cr3bp.leg import CR3BPRouteOptions, LegSolver
from orbit_opt.cr3bp.nlp import ChiEvaluator, Point, optimise_tr
from orbit_opt.cr3bp.request import CR3BP
from orbit_opt.kinds import JobKind, JobResult, ProblemCache, Route, RowKind, RowResult
from orbit_opt.verify.cr3bp import check_record

WARM = 6                      # energy costates lambda_r, lambda_v (internal units)
WARM_ROWS = 2                 # warm starts per row (multistep.ROUTES["cr3bp"].warm_rows)
# [energy m_f kg, converged 0/1, z_energy (6), utilisation, flyable 0/1, m_f at p = 1 kg]
ENERGY_OUT = 5 + WARM
P_NLP_START = 1.0
# Newton tries of the flyability test (route_job keeps CR3BPRouteOptions' 4): on L1 -> L2 seeds 1
# and 2, 1 try flagged the same 16 of 81 converged rows flyable as 4 did, in 40 % of the time
# (the test took 36 % of the global stage with 4), measured 2026-12-15
FLY_TRIES = 1
ENERGY_NFEV = 40              # hybr evaluations (each with its 6-column Jacobian) per start
# Utilisation at or below which a row stops trying further energy starts: on L1 -> L2 the
# fuel start at p = 1 converged at the paper-like points (utilisation 0.19-0.24, energy m_f
# ~996 kg) and at none of 4 DE candidates with utilisation 0.83-1.17 (the ~970 kg branch).
UTIL_MAX = 0.5


def _transfer_and_leg(problem):
    """(transfer problem, LegSolver) of a problem; building a LegSolver compiles (cached on
    disk by heyoka across processes)."""
    tp = problem.transfer
    # a problem may bring its own shooting (GTO: multiple shooting, cr3bp/gto.py)
    leg = tp.leg_solver() if hasattr(tp, "leg_solver") else LegSolver(tp.spacecraft, tp.constants)
    return tp, leg


SOLVERS = ProblemCache(_transfer_and_leg, size=4)


def chi_names(problem) -> list:
    return list(problem.transfer.chi_names)


def chi_bounds(problem):
    tp = problem.transfer
    return tp.lower(), tp.upper()


def n_chi(problem) -> int:
    return len(problem.transfer.chi_names)


def row_columns(problem) -> int:
    return n_chi(problem) + WARM * WARM_ROWS


def job_columns(problem) -> int:
    return n_chi(problem) + WARM


def _row_seed(row) -> int:
    """A seed from the row's bytes: the ACT samples depend on the row alone."""
    return int.from_bytes(hashlib.sha256(np.asarray(row, float).tobytes()).digest()[:4], "little")


def _energy_starts(problem, tp, leg, x0, warm):
    s = problem.search
    warm = np.asarray(warm, float).reshape(-1, WARM)
    starts = [w for w in warm if np.any(w != 0.0)]
    starts += [act_to_costates([0.0, 0.0, 0.0, 0.0, k * leg.T, 0.0], x0, leg.mu, tp.act_origin)
               for k in s.tangential_starts]
    return starts


def energy_rows(problem, rows):
    """[chi (internal: TOF TU, phases TU / angles rad), warm z (6 x WARM_ROWS, zeros = none)]
    -> [energy-optimal m_f kg, converged 0/1, z_energy (6), utilisation, flyable 0/1,
    m_f of the fuel solution at p = 1 kg (NaN if not flyable)] per row: Newton (hybr) from
    the warm starts, the tangential starts and `search.energy_starts` ACT samples (Table
    10's box).
    utilisation = propellant of the energy solution / (T_max / c x TOF), the propellant the
    engine can burn at full thrust in the TOF (the energy law's thrust is unbounded).
    flyable: the route job's first step, the fuel start at p = 1 (bounded thrust) from
    z_energy, converges; the energy law alone cannot tell (rows of utilisation 0.5-2.4 were
    flyable on L1 -> L2, others of 0.8-1.2 were not)."""
    tp, leg = SOLVERS.get(problem)
    s = problem.search
    k = n_chi(problem)
    ro = CR3BPRouteOptions(energy_starts=s.energy_starts)
    out = np.full((len(rows), ENERGY_OUT), math.nan)
    out[:, 1] = 0.0
    for i, row in enumerate(rows):
        chi, warm = row[:k], row[k:]
        try:
            x0, xf, tof = tp.boundary(chi)
            full = leg.T / leg.c * tof           # propagant burnt at full thrust over TOF [m0]
            m_dep = float(x0[6]) if len(x0) > 6 else 1.0   # after a spiral: lighter
            best = None
            # the first start that lands on a low-utilisation branch (<= UTIL_MAX) ends
            # the row; otherwise the best of all converged ones (several energy extremals
            # exist at one chi: 996, 966, 961 kg at the paper's point)
            # (no zero-costate start: it converged in 0 of 76 rows of a 16 x 4 run)
            for z0 in _energy_starts(problem, tp, leg, x0, warm) + \
                    leg.act_samples(x0, s.energy_starts, ro, tp.act_origin, _row_seed(row)):
                z, nF, ok, _ = leg.newton(x0, xf, tof, z0, "energy", max_nfev=ENERGY_NFEV)
                if not ok:
                    continue
                m = leg.energy_mass(x0, z, tof)
                if math.isfinite(m) and (best is None or m > best[0]):
                    best = (m, z)
                    if (m_dep - m) / full <= UTIL_MAX:
                        break
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            continue
        if best is not None:
            util = (m_dep - best[0]) / full
            out[i, 0] = best[0] * tp.spacecraft.m0_kg
            out[i, 1] = 1.0
            out[i, 2:2 + WARM] = best[1][:WARM]     # lambda(t0) (multiple shooting: lifted)
            out[i, 2 + WARM] = util
            fly, m1 = _flyable(leg, x0, xf, tof, best[1][:WARM])
            out[i, 3 + WARM] = fly
            out[i, 4 + WARM] = m1 * tp.spacecraft.m0_kg
    return out


def _flyable(leg, x0, xf, tof, z_energy) -> tuple[float, float]:
    """(1.0, m_f at p = 1 [m0]) if the fuel start at p = 1 (bounded thrust) converges from
    z_energy as route_job tries it (same costates and starts, but Newton from the
    best-ranked start only: a row flagged flyable is one route_job's fuel start will solve),
    else (0.0, NaN)."""
    try:
        r = leg.fuel_start(x0, xf, tof, z_energy, CR3BPRouteOptions(newton_tries=FLY_TRIES))
        m1 = math.nan if r is None else float(r.propagation.y[6])   # Newton's own propagation
        return (1.0, m1) if math.isfinite(m1) else (0.0, math.nan)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return 0.0, math.nan


def row_costs(problem, out):
    """DE cost of energy rows: -m_f of the fuel solution at p = 1 [kg] for a flyable row (its
    fuel start at p = 1 converged); -energy m_f / m0, in (-1, 0), for a converged but
    unflyable one, so every flyable row ranks first; 1.0 for a row without a converged energy
    solution. Over 57 flyable L1 -> L2 rows the p = 1 m_f ranks like the bang-bang m_f at the
    same chi with Spearman 0.966, the energy m_f with 0.784 (rows of the ~970 kg energy
    branch fly at 984-990 kg).

    Before 2026-12-15 a utilisation penalty stood in for the flyability test; it also rewarded
    a long TOF (utilisation falls as TOF grows on the same branch), so on L1 -> L2 with seeds 3
    and 7 the population drifted to TOF 28-30 d on the ~970 kg branch where no fuel start
    converged, and the run ended not_converged. With the test, seeds 1-10 all had 2-11
    flyable rows and all converged (docs/research-log/cr3bp-halo.md#flyable-rows-2026-12-15)."""
    m0 = problem.transfer.spacecraft.m0_kg
    fly = (out[:, 3 + WARM] > 0.5) & np.isfinite(out[:, 4 + WARM])
    return np.where(out[:, 1] > 0.5, np.where(fly, -out[:, 4 + WARM], -out[:, 0] / m0), 1.0)


def samples(tp, leg, chi, res, n: int = 401) -> dict:
    """Dense samples of a solved leg in the synodic frame (barycentric, km): t [d from t0],
    r [km], m [kg], throttle, switching function rho."""
    x0, xf, tof = tp.boundary(chi)
    c = tp.constants
    tg = np.linspace(0.0, tof, n)
    pr = leg.propagate(x0, res.z, tof, res.law, res.p or 1.0, t_grid=tg)
    prop = leg.propagator(res.law, res.p or 1.0)
    y = pr.y_grid
    return {"t_days": [float(c.tu_to_days(t)) for t in tg],
            "r_km": [[float(v) * c.length_km for v in row[0:3]] for row in y],
            "m_kg": [float(row[6]) * tp.spacecraft.m0_kg for row in y],
            "throttle": [float(u) for u in pr.u_grid],
            "rho": [prop.diagnostics(row)[1] for row in y]}


def route_job(problem, params, on_progress) -> JobResult:
    """[chi, z_energy] -> fuel start at p = 1 -> smoothing continuation -> exact bang-bang ->
    the trust-box NLP over chi (costate gradients), each stage published as progress."""
    tp, leg = SOLVERS.get(problem)
    s = problem.search
    k = n_chi(problem)
    chi0, ze = np.asarray(params[:k], float), np.asarray(params[k:], float)
    m0 = tp.spacecraft.m0_kg
    ro = CR3BPRouteOptions()
    t = time.perf_counter()
    # the fuel start at p = 1; when it fails, along the energy family toward longer TOF
    flown = tof_walk.fly(tp, leg, chi0, ze, ro)
    z1 = flown.z
    walk = [[tp.constants.tu_to_days(c), bool(e), bool(f)] for c, e, f in flown.tries]
    on_progress("continuation", 1, {"p": 1.0, "m_f_kg": math.nan, "converged": float(z1 is not None),
                                    "wall_s": time.perf_counter() - t},
                note="start" if not flown.walked else
                f"start after a TOF walk: {', '.join(f'{w[0]:.2f} d' for w in walk)}")
    if z1 is None:
        why = "fuel start at p = 1 did not converge"
        if flown.walked:
            why += f" (also along TOF: {len(walk) - 1} steps to {walk[-1][0]:.2f} d)"
        return JobResult(chi0, None, {"bang_bang": 0.0}, why)
    chi0 = flown.chi
    x0, xf, tof = tp.boundary(chi0)
    stages = [("start", 1.0, True, math.nan, time.perf_counter() - t)]
    # the walk stops at the first p = 2^k >= CR3BPRouteOptions.bang_bang_from whose bang-bang
    # Newton converges; its failed tries are progress entries too ("bang_bang_try")
    bb, z, p = leg.to_bang_bang(x0, xf, tof, z1, P_NLP_START, ro, stages)
    for i, st in enumerate(stages[1:]):
        p_st = math.inf if st[1] is None else st[1]      # the bang-bang stage has no p
        on_progress("continuation", i + 2, {"p": p_st, "m_f_kg": st[3] * m0,
                                            "converged": float(st[2]), "wall_s": st[4]},
                    note=st[0])
    if not bb.converged:
        return JobResult(chi0, None, {"bang_bang": 0.0, "p_reached": p},
                         f"bang-bang from p = {p:g} did not converge")
    names = chi_names(problem)
    n = {"solve": 0}

    class Publishing(ChiEvaluator):
        def add(self, chi, res):
            n["solve"] += 1
            on_progress("nlp", n["solve"], {**dict(zip(names, map(float, chi))),
                                            "m_f_kg": res.m_f * m0, "converged": 1.0})
            return super().add(chi, res)

    ev = Publishing(tp, leg=leg)
    start = Point(chi0.copy(), bb)
    ev.archive.append(start)
    t = time.perf_counter()
    if s.nlp_rounds > 0:
        stall = s.nlp_stall_kg / m0 if s.nlp_stall_evaluations > 0 else None
        o = optimise_tr(ev, start, radius=s.nlp_radius, rounds=s.nlp_rounds,
                        maxiter=s.nlp_iterations, halvings=s.nlp_halvings,
                        min_gain=1e-9 if stall is None else stall, stall_gain=stall,
                        stall_evaluations=s.nlp_stall_evaluations,
                        max_radius=s.nlp_radius * s.nlp_radius_factor,
                        min_radius=s.nlp_radius / s.nlp_radius_factor)
        final = Point(o.chi, o.res) if o.res.converged and o.res.m_f >= bb.m_f else start
        msg, nfev = f"{o.message} ({o.rounds} of {s.nlp_rounds} rounds)", o.nfev
    else:
        final, msg, nfev = start, "no NLP (search.nlp_rounds = 0)", 0
    nlp_s = time.perf_counter() - t
    # a phase the NLP took across its bound is stored back inside it (same transfer)
    final = Point(ev.wrap(final.chi), final.res)
    grad = ev.costate_gradient(final.chi, final.res)
    span = tp.upper() - tp.lower()
    rec = store.build_record(tp, final.chi, final.res, extra={
        "costate_gradient_per_chi": list(map(float, grad)),
        "gradient_scaled_kg": list(map(float, grad * span * m0)),
        "continuation": [{"stage": st[0], "p": st[1], "m_f_kg": st[3] * m0} for st in stages],
        **({"fuel_start_tof_walk": {"tries": walk, "columns": ["tof_days", "energy_converged",
                                                               "fuel_start_converged"],
                                    "from_tof_days": walk[0][0]}} if flown.walked else {}),
        "samples": samples(tp, leg, final.chi, final.res)})
    values = {"m_f_kg": final.m_f * m0, "bang_bang": 1.0, "p_reached": p,
              "bang_bang_start_m_f_kg": bb.m_f * m0, "nlp_evaluations": float(nfev),
              "nlp_s": nlp_s, "tof_walk_steps": float(len(walk) - 1)}
    note = (f"m_f {final.m_f * m0:.4f} kg at {dict(zip(names, np.round(final.chi, 6)))}, "
            f"{len(final.res.switch_times)} switches; bang-bang start {bb.m_f * m0:.4f} kg "
            f"(p reached {p:g}); NLP: {msg}, {nfev} evaluations, {nlp_s:.1f} s")
    return JobResult(np.asarray(final.chi), None, values, note, record=rec)


ROW_KINDS = {"cr3bp_energy": RowKind(CR3BP, row_columns, lambda p, r: RowResult(
    energy_rows(p, r), np.zeros(len(r), int)))}
JOB_KINDS = {"cr3bp_route": JobKind(CR3BP, job_columns, route_job)}
ROUTE = Route("cr3bp_energy", "cr3bp_route", chi_bounds, chi_names, check_record, warm=WARM,
              warm_rows=WARM_ROWS, costs=row_costs, restarts=True,
              periods=lambda p: p.transfer.periods())
