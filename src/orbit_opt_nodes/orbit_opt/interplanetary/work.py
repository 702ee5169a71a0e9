"""Row and job kinds of paper 001's two-body problems (the contract: orbit_opt.kinds)."""
from __future__ import annotations

import math

import numpy as np

from orbit_opt.constants import DAY_S
from orbit_opt.interplanetary import free_epoch, multileg
from orbit_opt.interplanetary import store as solution_io
from orbit_opt.interplanetary.leg_route import energy_mass, energy_solve
from orbit_opt.interplanetary.leg_shooting import Shooter
from orbit_opt.interplanetary.request import TWO_BODY
from orbit_opt.kinds import JobKind, JobResult, Route, RowKind, RowResult
from orbit_opt.verify.interplanetary import check_record


def single_leg(ip) -> bool:
    return ip.n_legs == 1 and ip.nodes[1].type == "rendezvous"


def energy_rows(problem, rows):
    """chi (multileg.chi_names: t0 MJD2000, TOFs d, ...) -> [energy-optimal m_f kg,
    converged 0/1] per row. One leg: one Newton solve from zero costates; a chain: its energy
    stage (multiple shooting, target homotopy for multi-revolution legs). A row longer than
    the problem's max_mission_days counts as not converged."""
    ip = problem.interplanetary
    out = []
    for chi in rows:
        if ip.max_mission_days is not None and \
                multileg.mission_days(ip, chi) > ip.max_mission_days:
            out.append([math.nan, 0.0])        # infeasible (e.g. GTOC3's 10 years): no solve
            continue
        try:
            if single_leg(ip):
                lp = ip.leg_problem(float(chi[0]), float(chi[1]))
                e = energy_solve(lp)
                out.append([energy_mass(lp, e.z) if e.converged else math.nan, float(e.converged)])
            else:
                m_f = multileg.energy_m_f_at(ip, chi)
                out.append([m_f, float(math.isfinite(m_f))])
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            out.append([math.nan, 0.0])
    return np.array(out, float).reshape(len(rows), 2)


def chain_route_job(problem, chi, on_progress) -> JobResult:
    """A chain of nodes: the full route at chi, then the NLP over chi (multileg.optimise)."""
    ip = problem.interplanetary
    n = {"solve": 0}

    class Publishing(multileg.ChainEvaluator):
        def solve(self, x, warm=True):
            sol = super().solve(x, warm)
            n["solve"] += 1
            if n["solve"] == 1:
                for k, st in enumerate(sol.stages):
                    on_progress("continuation", k + 1, {
                        "p": st.p if st.p is not None else 0.0, "m_f_kg": st.m_f_kg,
                        "residual": st.residual, "converged": float(st.converged)}, note=st.stage)
            on_progress("nlp", n["solve"], {**{nm: float(v) for nm, v in
                                               zip(multileg.chi_names(ip), x)},
                                            "m_f_kg": sol.m_f_kg,
                                            "converged": float(sol.converged)})
            return sol

    s = problem.search
    try:
        opt = multileg.optimise(ip, chi, evaluator=Publishing(ip),
                                maxiter=getattr(s, "nlp_iterations", 30),
                                max_wall_s=getattr(s, "nlp_max_wall_s", None))
    except multileg.NoConvergedPoint as exc:   # this candidate fails; the run goes on
        return JobResult(np.asarray(chi, float), None, {"solves": float(n["solve"])},
                         f"chain route did not converge: {exc}")
    sol = opt.solution
    bang = sol.converged and sol.law == "bang_bang"
    values = {"m_f_kg": opt.m_f_kg, "bang_bang": float(bang), "solves": float(opt.evaluations),
              "nlp_wall_s": float(opt.wall_s)}
    if not sol.converged:
        return JobResult(np.asarray(opt.chi), None, values, "chain route did not converge")
    rec = multileg.solution_record(ip, opt.chi, sol, extra={"gradient_kg": list(map(float, opt.gradient)),
                                                           "active_bounds": opt.active_bounds,
                                                           "nlp_message": opt.message,
                                                           "nlp_wall_s": float(opt.wall_s)})
    note = (f"m_f {opt.m_f_kg:.4f} kg, {len(sol.switch_times_s)} switches, law {sol.law}; "
            f"NLP: {opt.message}; on bounds: {', '.join(opt.active_bounds) or 'none'}")
    return JobResult(np.asarray(opt.chi), None, values, note, record=rec)


def route_job(problem, chi, on_progress) -> JobResult:
    """energy -> continuation -> bang-bang at chi, then the NLP over chi (free epochs)."""
    ip = problem.interplanetary
    if not single_leg(ip):
        return chain_route_job(problem, chi, on_progress)
    n = {"solve": 0}
    first = {}

    class Publishing(free_epoch.EpochEvaluator):
        def solve(self, t0, tof, warm=True):
            pt = super().solve(t0, tof, warm)
            n["solve"] += 1
            if not first and pt.solution.stages:
                first["stages"] = pt.solution.stages
                for k, st in enumerate(pt.solution.stages):
                    on_progress("continuation", k + 1, {
                        "p": st.p if st.p is not None else 0.0, "m_f_kg": st.m_f_kg,
                        "residual": st.residual, "converged": float(st.converged),
                        "wall_s": st.wall_s}, note=st.stage)
            on_progress("nlp", n["solve"], {"t0_mjd2000": t0, "tof_days": tof,
                                            "m_f_kg": pt.m_f_kg,
                                            "dmf_dt0_kg_day": pt.dmf_dt0_kg_day,
                                            "dmf_dtof_kg_day": pt.dmf_dtof_kg_day,
                                            "converged": float(pt.solution.converged)})
            return pt

    ev = Publishing(ip)
    res = free_epoch.optimise(ip, float(chi[0]), float(chi[1]), evaluator=ev)
    sol = res.point.solution if hasattr(res, "point") else None
    if sol is None:
        sol = ev.solve(res.t0_mjd2000, res.tof_days)
    bang = sol.converged and sol.law == "bang_bang"
    values = {"m_f_kg": res.m_f_kg, "t0_mjd2000": res.t0_mjd2000, "tof_days": res.tof_days,
              "bang_bang": float(bang), "solves": float(res.evaluations)}
    if not sol.converged:
        return JobResult(np.array([res.t0_mjd2000, res.tof_days]), None, values,
                         f"route did not converge at t0 {res.t0_mjd2000:.2f}, TOF {res.tof_days:.2f} d")
    stages = [{"stage": st.stage, "p": st.p, "m_f_kg": st.m_f_kg,
               "t_days": None if st.t_s is None else [float(x) / DAY_S for x in st.t_s],
               "u": None if st.u is None else [float(x) for x in st.u]}
              for st in first.get("stages", [])]
    rec = solution_io.solution_record(ip, res.t0_mjd2000, res.tof_days, sol, extra={
        "gradient_kg_day": list(res.gradient_kg_day), "continuation": stages,
        "samples": samples(ip.leg_problem(res.t0_mjd2000, res.tof_days), sol)})
    note = (f"m_f {res.m_f_kg:.4f} kg at t0 {res.t0_mjd2000:.4f}, TOF {res.tof_days:.4f} d, "
            f"{len(sol.switch_times_s)} switches, law {sol.law}; NLP: {res.message}")
    return JobResult(np.array([res.t0_mjd2000, res.tof_days]), None, values, note, record=rec)


def samples(leg_problem, sol, n: int = 601) -> dict:
    """Dense samples of a solved leg (heliocentric ICRF): t [d from t0], r [km], m [kg],
    throttle, switching function rho."""
    sh = Shooter(leg_problem, sol.law, p=sol.p or 1.0)
    tg = np.linspace(0.0, sh.tf, n)
    _, pr = sh.residual(sol.z, t_grid=tg)
    sc = sh.sc
    y = pr.y_grid
    rho = [float(sh.propagator.diagnostics(row)[1]) for row in y]
    return {"t_days": [float(t) * sc.tu_s / DAY_S for t in tg],
            "r_km": [[float(v) * sc.length_km for v in row[0:3]] for row in y],
            "m_kg": [float(row[6]) * sc.mass_kg for row in y],
            "throttle": [float(u) for u in pr.u_grid], "rho": rho}


def chi_bounds(problem) -> tuple[np.ndarray, np.ndarray]:
    """The chi box (multileg.chi_names order): lower and upper bounds."""
    b = np.array(multileg.chi_bounds(problem.interplanetary), float)
    return b[:, 0], b[:, 1]


def chi_names(problem) -> list[str]:
    return multileg.chi_names(problem.interplanetary)


def n_chi(problem) -> int:
    return len(chi_names(problem))


ROW_KINDS = {"two_body_energy": RowKind(TWO_BODY, n_chi, lambda p, r: RowResult(
    energy_rows(p, r), np.zeros(len(r), int)))}
JOB_KINDS = {"two_body_route": JobKind(TWO_BODY, n_chi, route_job)}
ROUTE = Route("two_body_energy", "two_body_route", chi_bounds, chi_names, check_record)

