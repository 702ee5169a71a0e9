"""Message <-> core conversion, in one place. Nodes call only these."""
from __future__ import annotations

import json
from dataclasses import asdict, fields

import numpy as np
from orbit_opt import registry
from orbit_opt.constants import MU_EARTH_KM3_S2
from orbit_opt.equinoctial import problem as P
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.equinoctial.units import DU_KM
from orbit_opt.errors import ProblemError
from orbit_opt.views import record as record_view
from orbit_opt_msgs import msg as M


def _fill(msg, data: dict):
    for k, v in data.items():
        setattr(msg, k, v)
    return msg


def orbit_to_msg(o: P.Orbit) -> M.ClassicalElements:
    return _fill(M.ClassicalElements(), {k: (bool(v) if isinstance(v, bool) else float(v))
                                         for k, v in asdict(o).items()})


def problem_to_msg(p) -> M.TransferProblem:
    if registry.dynamics_of(p) in registry.DEFINITION_DYNAMICS:
        return M.TransferProblem(name=p.name, description=p.description, method=p.method,
                                 dynamics=p.dynamics, definition_json=p.to_json())
    m = M.TransferProblem()
    m.name = p.name
    m.description = p.description
    m.initial_orbit = orbit_to_msg(p.initial_orbit)
    m.final_orbit = orbit_to_msg(p.final_orbit)
    m.constrained_final = [bool(b) for b in p.constrained_final]
    m.spacecraft = _fill(M.Spacecraft(), {k: float(v) for k, v in asdict(p.spacecraft).items()})
    m.mu_km3_s2 = float(p.mu_km3_s2)
    m.du_km = float(p.du_km)
    m.bounds = M.ParameterBounds(names=list(P.PARAMETER_NAMES), lower=p.lower, upper=p.upper)
    m.cost_variant = p.cost_variant
    m.unit_costate = bool(p.unit_costate)
    m.de = _fill(M.DESettings(), asdict(p.de))
    m.refinement = _fill(M.RefinementSettings(), asdict(p.refinement))
    m.method = p.method
    m.continuation = _fill(M.ContinuationSettings(), asdict(p.continuation))
    return m


def _msg_fields(msg) -> dict:
    return {name: getattr(msg, name) for name in msg.get_fields_and_field_types()}


def _settings_dict(msg, cls) -> dict:
    """Zero / empty numeric fields fall back to the core defaults; booleans and seed as given."""
    defaults = cls()
    out = {}
    for f in fields(cls):
        v = getattr(msg, f.name)
        d = getattr(defaults, f.name)
        if isinstance(d, bool) or f.name == "seed":
            out[f.name] = bool(v) if isinstance(d, bool) else int(v)
        elif isinstance(d, str):
            out[f.name] = v or d
        elif isinstance(d, int):
            out[f.name] = int(v) if v else d
        else:
            out[f.name] = float(v) if v else d
    return out


def problem_from_msg(m: M.TransferProblem):
    """Validated core problem (Problem, TwoBodyProblem or CR3BPProblem by m.dynamics); raises ProblemError
    naming the field."""
    if m.dynamics not in ("", "mee") + registry.DEFINITION_DYNAMICS:
        raise ProblemError(f"dynamics: unknown {m.dynamics!r}; expected one of "
                             f"{', '.join(('mee',) + registry.DEFINITION_DYNAMICS)}")
    if m.dynamics in registry.DEFINITION_DYNAMICS:
        try:
            d = json.loads(m.definition_json)
        except json.JSONDecodeError as exc:
            raise ProblemError(f"definition_json: invalid JSON ({exc})")
        if isinstance(d, dict) and m.name and d.get("name") != m.name:
            raise ProblemError(f"definition_json: name {d.get('name')!r} differs from {m.name!r}")
        if isinstance(d, dict) and d.get("dynamics", m.dynamics) != m.dynamics:
            raise ProblemError(f"definition_json: dynamics {d.get('dynamics')!r} differs "
                                 f"from {m.dynamics!r}")
        if isinstance(d, dict):
            d = {**d, "dynamics": m.dynamics}
        return registry.any_problem_from_dict(d)
    b = m.bounds
    if not (len(b.names) == len(b.lower) == len(b.upper)):
        raise ProblemError("bounds: names, lower and upper must have the same length")
    if len(set(b.names)) != len(b.names):
        raise ProblemError("bounds: duplicate parameter names")
    data = dict(
        name=m.name, description=m.description,
        initial_orbit=_msg_fields(m.initial_orbit), final_orbit=_msg_fields(m.final_orbit),
        constrained_final=[bool(x) for x in m.constrained_final],
        spacecraft=_msg_fields(m.spacecraft),
        mu_km3_s2=float(m.mu_km3_s2) or MU_EARTH_KM3_S2,
        du_km=float(m.du_km) or DU_KM,
        bounds={n: [float(lo), float(hi)] for n, lo, hi in zip(b.names, b.lower, b.upper)},
        cost_variant=m.cost_variant or "eq31",
        unit_costate=bool(m.unit_costate),
        de=_settings_dict(m.de, P.DESettings),
        refinement=_settings_dict(m.refinement, P.RefinementSettings),
        method=m.method or P.Problem.__dataclass_fields__["method"].default,
        continuation=_settings_dict(m.continuation, P.ContinuationSettings),
    )
    return P.problem_from_dict(data)


def as_float_list(a) -> list:
    return [float(x) for x in np.asarray(a, float).ravel()]


def stamp_now(node):
    return node.get_clock().now().to_msg()


def trajectory_to_msg(samples, run_id: str = "", problem: str = "", stamp=None) -> M.Trajectory:
    t = M.Trajectory()
    if stamp is not None:
        t.stamp = stamp
    t.run_id, t.problem = run_id, problem
    t.t_s = as_float_list(samples.t_s)
    t.state_dim = 7
    t.states = as_float_list(samples.states)
    t.position_km = as_float_list(samples.position_km)
    t.switching_function = as_float_list(samples.switching_function)
    t.alpha_rad = as_float_list(samples.alpha_rad)
    t.beta_rad = as_float_list(samples.beta_rad)
    t.throttle = as_float_list(samples.throttle)
    t.arcs = [M.Arc(type=M.Arc.POWERED if p else M.Arc.COAST, t_start_s=float(a), t_end_s=float(b))
              for p, a, b in samples.arcs]
    t.frame = "earth_inertial"
    return t


def evaluation_to_result(e, chi, residual_names, *, run_id="", problem="", status=0, error="",
                         trajectory=None, evaluations=0, generations=0, wall_time_s=0.0,
                         stamp=None) -> M.TransferResult:
    r = M.TransferResult()
    if stamp is not None:
        r.stamp = stamp
    r.run_id, r.problem, r.status, r.error = run_id, problem, int(status), error
    if e is not None:
        r.tf_s, r.x7f, r.j_mod, r.h_f = float(e.tf_s), float(e.x7f), float(e.j_mod), float(e.h_f)
        r.residual_names = list(residual_names)
        r.residuals = as_float_list(e.residuals)
        r.powered_arcs = int(e.powered_arcs)
    if chi is not None:
        r.parameter_names = list(P.PARAMETER_NAMES)
        r.parameters = as_float_list(chi)
    if trajectory is not None:
        r.trajectory = trajectory
    r.evaluations, r.generations, r.wall_time_s = int(evaluations), int(generations), float(wall_time_s)
    return r


def row_to_result(p, row, cost, **kw) -> M.TransferResult:
    """TransferResult of a DE row alone (a run stopped before any route): its chi in the
    dynamics' parameter names and, for paper 000, the row re-evaluated at the refinement
    tolerance (x7f, t_f, J_mod, residuals of the point returned); kw as
    evaluation_to_result's."""
    dyn = registry.dynamics_of(p)
    if dyn in registry.ROUTES:
        r = evaluation_to_result(None, row, [], **kw)
        r.parameter_names = list(registry.ROUTES[dyn].chi_names(p))
        return r
    ev = TransferEvaluator(p, tol=p.refinement.integration_tolerance)
    return evaluation_to_result(ev.evaluate(np.asarray(row, float)), row, ev.residual_names,
                                **kw)


def result_to_dict(r: M.TransferResult) -> dict:
    """The CLI's --json view: keys as in the stored-solution files (paper 001 problems: the
    stored-solution record's keys, m_f_kg, nodes, legs, ..., merged in)."""
    names = {0: "success", 1: "not_converged", 2: "cancelled", 3: "failed", 4: "invalid_request"}
    d = {
        "run_id": r.run_id, "problem": r.problem, "overrides": list(r.overrides),
        "status": names.get(r.status, str(r.status)),
        "error": r.error, "x7f": r.x7f, "tf_s": r.tf_s, "J_mod": r.j_mod, "H_f": r.h_f,
        "powered_arcs": r.powered_arcs,
        "residuals": dict(zip(r.residual_names, r.residuals)),
        "parameters": dict(zip(r.parameter_names, r.parameters)),
        "evaluations": r.evaluations, "generations": r.generations, "wall_time_s": r.wall_time_s,
        "method": r.method,
    }
    if r.solution_json:
        rec = json.loads(r.solution_json)
        rec.pop("samples", None)
        rec.pop("continuation", None)
        d.update(rec)
        d["problem"] = r.problem
    return d


def record_to_result(rec: dict, chi, *, run_id, problem, status, error, evaluations, generations,
                     wall_time_s, stamp, method) -> M.TransferResult:
    """TransferResult of a paper 001 outcome: x7f = m_f/m0, tf_s = total time of flight, the
    full record (stored-solution keys, continuation stages, samples) in solution_json."""
    r = M.TransferResult(run_id=run_id, problem=problem, status=int(status), error=error,
                         evaluations=int(evaluations), generations=int(generations),
                         wall_time_s=float(wall_time_s), method=method)
    if stamp is not None:
        r.stamp = stamp
    view = None
    if rec is not None:
        view = record_view.view(rec, chi)
        r.x7f = rec["m_f_kg"] / rec["spacecraft"]["m0_kg"]
        r.tf_s = view.tf_s
        r.solution_json = json.dumps(rec)
        r.trajectory = samples_to_trajectory(rec.get("samples"), view, run_id, problem, stamp)
        r.powered_arcs = len(r.trajectory.arcs) and sum(a.type == M.Arc.POWERED for a in r.trajectory.arcs)
    if chi is not None:
        r.parameter_names = (view.parameter_names if view is not None else
                             ["t0_mjd2000"] + [f"tof{k + 1}_days" for k in range(len(chi) - 1)])
        r.parameters = as_float_list(chi)
    return r


def samples_to_trajectory(smp, view, run_id, problem, stamp) -> M.Trajectory:
    """Trajectory of a record's samples (t_days, r_km, m_kg, throttle, rho) in view.frame."""
    t = M.Trajectory(run_id=run_id, problem=problem, frame=view.frame)
    if stamp is not None:
        t.stamp = stamp
    if not smp:
        return t
    t.t_s = [d * 86400.0 for d in smp["t_days"]]
    t.state_dim = 4   # x, y, z [km], m [kg]
    t.states = [v for r, m in zip(smp["r_km"], smp["m_kg"]) for v in (*r, m)]
    t.position_km = [v for r in smp["r_km"] for v in r]
    t.throttle = as_float_list(smp["throttle"])
    t.switching_function = as_float_list(smp["rho"])
    edges = [0.0] + list(view.switch_s) + [view.tf_s]
    on = smp["throttle"][0] > 0.5
    for a, b in zip(edges[:-1], edges[1:]):
        t.arcs.append(M.Arc(type=M.Arc.POWERED if on else M.Arc.COAST, t_start_s=a, t_end_s=b))
        on = not on
    return t


def progress_msg(run_id, source, stage, index, values: dict, note="", job=0, stamp=None) -> M.Progress:
    m = M.Progress(run_id=run_id, source=source, stage=stage, index=int(index), job=int(job),
                   names=list(values), values=[float(v) for v in values.values()], note=note)
    if stamp is not None:
        m.stamp = stamp
    return m


def fill_job_response(resp, r, *, run_id="", problem="", wall_time_s=0.0):
    """Refine response from a strategies.JobResult."""
    resp.ok = True
    names = [] if r.evaluation is None else [f"r{i}" for i in range(len(r.evaluation.residuals))]
    resp.result = evaluation_to_result(
        r.evaluation, r.chi, names, run_id=run_id, problem=problem,
        status=0 if (r.evaluation is not None and r.evaluation.status == 0) else 1,
        wall_time_s=wall_time_s)
    if r.record is not None:
        resp.result.solution_json = json.dumps(r.record)
        if r.chi is not None:
            resp.result.parameters = as_float_list(r.chi)
    resp.names = list(r.values)
    resp.values = [float(v) for v in r.values.values()]
    resp.note = r.note
    return resp


def job_result_from_response(resp):
    """strategies.JobResult from a Refine response (evaluation rebuilt from the result)."""
    from orbit_opt.equinoctial.cost import Evaluation
    from orbit_opt.strategies import JobResult
    r = resp.result
    chi = np.asarray(r.parameters, float) if len(r.parameters) else None
    e = None
    if r.solution_json:
        return JobResult(chi, None, dict(zip(resp.names, resp.values)), resp.note,
                         record=json.loads(r.solution_json))
    if chi is not None:
        e = Evaluation(j_mod=r.j_mod, status=0 if r.status == 0 else 1,
                       residuals=np.asarray(r.residuals, float), x7f=r.x7f, tf_s=r.tf_s,
                       h_f=r.h_f, powered_arcs=int(r.powered_arcs))
    return JobResult(chi, e, dict(zip(resp.names, resp.values)), resp.note)
