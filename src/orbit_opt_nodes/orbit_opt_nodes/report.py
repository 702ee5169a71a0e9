"""Figures and a summary of one run, read only from its MCAP log."""
from __future__ import annotations

import glob
import json
import os

import numpy as np

from orbit_opt.equinoctial import cases as equinoctial_cases
from orbit_opt.views import plots, scene

from . import common, viz
from .convert import result_to_dict
from .runlog import LogError, being_written, read_messages


def load_run(path: str) -> dict:
    conv, result, trajs, catalog, progress, markers = [], None, [], None, [], []
    for topic, _, msg, log_ns, _ in read_messages(path):
        if topic == viz.MARKERS_TOPIC:
            markers.append(msg)
        elif topic == f"{common.NS}/convergence":
            conv.append(msg)
        elif topic == common.PROGRESS_TOPIC:
            progress.append(msg)
        elif topic == f"{common.NS}/result":
            result = msg
        elif topic == f"{common.NS}/trajectory":
            trajs.append(msg)
        elif topic == f"{common.NS}/problems":
            catalog = msg
    if result is None and not conv and not progress:
        raise LogError(f"{path}: no orbit_opt run in this log")
    return dict(convergence=conv, result=result, trajectories=trajs, catalog=catalog,
                progress=progress, markers=markers)


def _paper001_figures(r, out_dir, title) -> dict:
    """Heliocentric trajectory (thrust arcs thick, node markers, body orbits), thrust profile
    with node times, the continuation's throttle profiles and m_f per step: all from the log."""
    rec = json.loads(r.solution_json)
    smp = rec.get("samples")
    files = {}
    if smp and rec.get("dynamics") == "cr3bp":
        p = os.path.join(out_dir, "trajectory.png")
        plots.synodic(p, smp["r_km"], smp["throttle"], scene.record_scene(rec),
                      f"{title}: m_f {rec['m_f_kg']:.4f} kg, TOF {rec['tof_days']:.3f} d")
        files["trajectory"] = p
        p = os.path.join(out_dir, "thrust.png")
        day = rec["time_unit_s"] / 86400.0
        t, u = list(smp["t_days"]), list(smp["throttle"])
        marks = [("switch", s * day) for s in rec["switch_times"]]
        if rec.get("spiral"):        # the spiral before the leg: maximum thrust, t < 0
            t = [-float(rec["spiral"]["duration"]) * day, 0.0] + t
            u = [1.0, 1.0] + u
            marks = [("spiral end", 0.0)] + marks
        plots.thrust_profile(p, t, u, marks, title)
        files["thrust"] = p
    elif smp:
        t0 = rec["legs"][0]["t0_mjd2000"]
        orbits, nodes = scene.body_orbits(rec)   # the markers' body orbits too
        p = os.path.join(out_dir, "trajectory.png")
        plots.heliocentric(p, smp["r_km"], smp["throttle"], nodes, orbits,
                           f"{title}: m_f {rec['m_f_kg']:.2f} kg")
        files["trajectory"] = p
        p = os.path.join(out_dir, "thrust.png")
        plots.thrust_profile(p, smp["t_days"], smp["throttle"],
                             [(nd["body"], nd["t_mjd2000"] - t0) for nd in rec["nodes"]], title)
        files["thrust"] = p
    if rec.get("continuation"):
        p = os.path.join(out_dir, "continuation.png")
        plots.continuation_profiles(p, rec["continuation"], title)
        files["continuation"] = p
    return files


def _family_figure(run, path, problem, title) -> bool:
    """x7f against t_f from the family progress messages; False if the run has none."""
    fams, mt, ft = {}, [], []
    for m in run["progress"]:
        v = dict(zip(m.names, m.values))
        if m.stage == "family" and v.get("event_ok", 1.0) == 1.0:
            tf, x = fams.setdefault(m.job, ([], []))
            tf.append(v["tf_s"])
            x.append(v["x7f"])
        elif m.stage == "min_time":
            mt.append((v["tf_s"], v["x7f"]))
        elif m.stage == "free_time":
            ft.append((v["tf_s"], v["x7f"]))
    if not fams:
        return False
    plots.family(path, fams, mt, ft, equinoctial_cases.PRINTED_TRANSFERS.get(problem, ()), title)
    return True


def _orbits(run, problem_name):
    cat = run["catalog"]
    if cat is None:
        return []
    for p in cat.problems:
        if p.name == problem_name:
            return scene.reference_orbits(p)   # the markers' orbits too
    return []


def _markers_figure(run, path, title) -> bool:
    """Top view of the last MarkerArray in the log, drawn from the markers themselves."""
    if not run["markers"]:
        return False
    arr = run["markers"][-1]
    frame = next((m.header.frame_id for m in arr.markers if m.header.frame_id), "")
    unit = f"m; {viz.scale_of(arr) or 'scale unknown'}; frame {frame}"
    plots.markers_top(path, viz.plot_items(arr), unit, f"{title}: /orbit_opt/trajectory_markers")
    return True


def report(path: str, out_dir: str) -> dict:
    run = load_run(path)
    os.makedirs(out_dir, exist_ok=True)
    files = {}
    conv = run["convergence"]
    r = run["result"]
    first = conv[0].run_id if conv else (run["progress"][0].run_id if run["progress"] else "")
    title = f"{r.problem if r else ''} run {r.run_id if r else first}"
    if conv:
        p = os.path.join(out_dir, "convergence.png")
        plots.convergence(p, np.arange(len(conv)), np.array([c.best_j_mod for c in conv]),
                          np.array([c.median_j_mod for c in conv]), title)
        files["convergence"] = p
    problem = r.problem if r is not None else ""
    p = os.path.join(out_dir, "family.png")
    if _family_figure(run, p, problem, title):
        files["family"] = p
    p = os.path.join(out_dir, "markers_top.png")
    if _markers_figure(run, p, title):
        files["markers_top"] = p
    if r is not None and r.solution_json:
        files.update(_paper001_figures(r, out_dir, title))
        traj = None
    else:
        traj = r.trajectory if (r is not None and len(r.trajectory.t_s)) else (
            run["trajectories"][-1] if run["trajectories"] else None)
    if traj is not None and len(traj.t_s):
        t = np.asarray(traj.t_s)
        files.update(plots.trajectory_figures(
            out_dir, "", t, np.asarray(traj.states).reshape(len(t), traj.state_dim),
            np.asarray(traj.position_km).reshape(len(t), 3), np.asarray(traj.switching_function),
            np.asarray(traj.alpha_rad), np.asarray(traj.beta_rad), np.asarray(traj.throttle),
            _orbits(run, traj.problem), title))
    summary = result_to_dict(r) if r is not None else {"run_id": first, "status": "incomplete"}
    arcs = traj.arcs if traj is not None else (r.trajectory.arcs if r is not None else [])
    summary["arcs"] = [{"type": "powered" if a.type == 1 else "coast", "t_start_s": a.t_start_s,
                        "t_end_s": a.t_end_s} for a in arcs]
    summary["generations_logged"] = len(conv)
    summary["progress_logged"] = len(run["progress"])
    summary["log"] = os.path.abspath(path)
    summary["figures"] = {k: os.path.basename(v) for k, v in files.items()}
    with open(os.path.join(out_dir, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2, sort_keys=True)
    with open(os.path.join(out_dir, "summary.md"), "w") as fh:
        fh.write(markdown(summary))
    return summary


def markdown(s: dict) -> str:
    lines = [f"# Run {s.get('run_id', '')}: {s.get('problem', '')}", "",
             f"- status: {s.get('status')}" + (f" ({s['error']})" if s.get("error") else "")]
    if "m_f_kg" in s and s.get("dynamics") == "cr3bp":
        lines += [f"- m_f: {s['m_f_kg']:.4f} kg (m0 {s['spacecraft']['m0_kg']:g} kg), "
                  f"TOF {s['tof_days']:.4f} d, {len(s.get('switch_times', []))} switches",
                  f"- wall time {s['wall_time_s']:.1f} s", "",
                  "| chi | value (TU / rad) |", "|---|---|"]
        lines += [f"| {k} | {v:.10g} |" for k, v in s["chi"].items()]
    elif "m_f_kg" in s:
        lines += [f"- m_f: {s['m_f_kg']:.4f} kg (m0 {s['spacecraft']['m0_kg']:g} kg), "
                  f"{len(s.get('switch_times_mjd2000', []))} switches", "",
                  "| node | body | t [MJD2000] |", "|---|---|---|"]
        lines += [f"| {n['type']} | {n['body']} | {n['t_mjd2000']:.4f} |" for n in s["nodes"]]
    elif s.get("parameters"):
        lines += [f"- t_f: {s['tf_s']:.1f} s", f"- x7f: {s['x7f']:.5f}",
                  f"- J_mod: {s['J_mod']:.3e}", f"- H_f: {s['H_f']:.3e}",
                  f"- powered arcs: {s['powered_arcs']}",
                  f"- evaluations: {s['evaluations']} in {s['generations']} generations, "
                  f"wall time {s['wall_time_s']:.1f} s", "", "| residual | value |", "|---|---|"]
        lines += [f"| {k} | {v:.3e} |" for k, v in s["residuals"].items()]
        lines += ["", "| arc | start [s] | end [s] |", "|---|---|---|"]
        lines += [f"| {a['type']} | {a['t_start_s']:.1f} | {a['t_end_s']:.1f} |" for a in s["arcs"]]
        lines += ["", "| parameter | value |", "|---|---|"]
        lines += [f"| {k} | {v:.12g} |" for k, v in s["parameters"].items()]
    lines += ["", *[f"![{k}]({v})" for k, v in s.get("figures", {}).items()], ""]
    return "\n".join(lines)


def list_runs(directory: str) -> list[dict]:
    rows = []
    for path in sorted(glob.glob(os.path.join(directory, "*.mcap")), key=os.path.getmtime):
        if being_written(path):
            rows.append({"file": os.path.basename(path), "recording": True})
            continue
        try:
            run = load_run(path)
        except LogError as exc:
            rows.append({"file": os.path.basename(path), "log_error": str(exc)})
            continue
        r = run["result"]
        row = {"file": os.path.basename(path), "messages_convergence": len(run["convergence"])}
        if r is not None:
            row.update(result_to_dict(r))
            row.pop("residuals")
            row.pop("parameters")
        rows.append(row)
    return rows
