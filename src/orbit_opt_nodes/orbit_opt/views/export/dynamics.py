"""A stored result record re-propagated as legs, per dynamics, with the solvers' own
propagators (the exports show what the pipeline computed; the tests check them against
independent equations).

- "mee" (paper 000): equinoctial.cost.TransferEvaluator on the record's chi, its recorded
  Taylor segments evaluated at the sample times; MEE -> Cartesian (Walker et al.), the
  thrust along -B^T lambda (LVLH) turned into the inertial axes.
- "two_body_cartesian": each leg from its own x0, lambda0 (as verify.interplanetary checks
  them), propagation.cartesian's bang-bang propagator in the scaling of interplanetary.scaling;
  a stay at a rendezvous body (t_mjd2000 .. t_leave_mjd2000) from the body's ephemeris.
- "cr3bp": the spiral (cr3bp.spiral, maximum thrust along the synodic velocity) where there
  is one, then each shooting segment from its own x0, lambda0 with cr3bp.leg.LegSolver.

Each checks the re-propagated final mass against the record's, so a record paired with the
wrong problem fails with a message instead of exporting another trajectory.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from orbit_opt.constants import AU_KM, DAY_S
from orbit_opt.cr3bp import spiral as cr3bp_spiral
from orbit_opt.cr3bp.earth_moon import SystemConstants
from orbit_opt.cr3bp.leg import LegSolver
from orbit_opt.ephemeris import body_state
from orbit_opt.equinoctial import cases as equinoctial_cases
from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.equinoctial.elements import lvlh_frame, mee_to_cartesian
from orbit_opt.equinoctial.problem import problem_from_dict
from orbit_opt.interplanetary.scaling import Scaling
from orbit_opt.propagation.cartesian import LegPropagator
from orbit_opt.propagation.status import Status
from orbit_opt.spacecraft import Spacecraft
from orbit_opt.views.export.frames import (
    ExportError,
    Frame,
    frame_bias_matrix,
    ns_from_mjd2000,
    rotate_z,
    synodic_to_inertial,
)
from orbit_opt.views.export.trajectory import MAX_STEP_S, Leg, States, kepler_step, pieces

MASS_TOL_KG = 1e-3           # re-propagated final mass vs the record's
X7F_TOL = 1e-6               # paper 000: final mass ratio
TOL = 1e-13                  # paper 001's integration tolerance (its records' problem_definition)
SPIRAL_TOL_LU = 1e-7         # spiral end vs the first leg's start (verify.cr3bp's)


@dataclass
class Source:
    """What a dynamics gives the sampler: legs, the departure epoch and its comments."""
    legs: list
    epoch0_ns: int
    native_time: str
    comments: list


def _unit(x: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(x, axis=1, keepdims=True)
    return np.divide(x, n, out=np.zeros_like(x), where=n > 0)


def _clip(t, lo, hi) -> np.ndarray:
    return np.clip(np.asarray(t, float), lo, hi)


@contextmanager
def _malformed(what: str):
    """A record read inside: a missing or malformed key becomes an ExportError naming
    `what` record it is (ExportErrors pass through)."""
    try:
        yield
    except ExportError:
        raise
    except (KeyError, IndexError, TypeError, ValueError) as exc:   # ProblemError is one
        raise ExportError(f"record: a {what} key missing or malformed ({exc!r})") from None


def _mass_check(where: str, m_kg: float, rec_kg) -> None:
    if rec_kg is not None and not abs(m_kg - float(rec_kg)) <= MASS_TOL_KG:
        raise ExportError(f"{where}: final mass re-propagates to {m_kg:.6f} kg, the record "
                          f"says {float(rec_kg):.6f} kg")


# ---- paper 000 ----------------------------------------------------------------------------

def mee_source(rec: dict, problem, epoch0_ns: int) -> Source:
    """Paper 000's record (equinoctial.store keys: parameters, tf_s, x7f, ...) on `problem`.

    Raises
    ------
    ExportError
        When chi is missing, does not propagate to t_f, or gives another x7f.
    """
    try:
        chi = equinoctial_store.chi_of(rec)
    except (KeyError, TypeError, ValueError) as exc:
        raise ExportError(f"record: paper 000 parameters missing or not numbers "
                          f"({exc!r})") from None
    tol = float(rec.get("integration_tolerance") or problem.refinement.integration_tolerance)
    ev = TransferEvaluator(problem, tol=tol)
    e = ev.evaluate(chi, record=True)
    if e.status != Status.OK:
        raise ExportError(f"record: chi does not propagate to t_f on {problem.name!r} "
                          f"({e.status.name}; not a solution of this problem?)")
    if "x7f" in rec and not abs(e.x7f - float(rec["x7f"])) <= X7F_TOL:
        raise ExportError(f"record: x7f re-propagates to {e.x7f:.8f}, the record says "
                          f"{float(rec['x7f']):.8f} (not a solution of {problem.name!r}?)")
    tu, du = ev.tu_s, problem.du_km
    segs = [(a * tu, b * tu, c) for a, b, _, c in e.segments if b > a]
    starts = np.array([s[0] for s in segs])
    m0 = problem.spacecraft.initial_mass_kg
    t_max = problem.spacecraft.max_thrust_n
    max_step = MAX_STEP_S["mee"]

    def evaluate(t_s, u):
        k_of = np.clip(np.searchsorted(starts, t_s, side="right") - 1, 0, len(segs) - 1)
        y = np.empty((len(t_s), 14))
        for k in np.unique(k_of):
            sel = k_of == k
            y[sel] = np.atleast_2d(segs[k][2](t_s[sel] / tu))
        r, v, d = (np.empty((len(t_s), 3)) for _ in range(3))
        for i, row in enumerate(y):
            r[i], v[i] = mee_to_cartesian(row[:6])
            btl = np.asarray(ev.prop.diagnostics(row)[3], float)   # B^T lambda, LVLH
            d[i] = lvlh_frame(r[i], v[i]).T @ (-btl / np.linalg.norm(btl))
        return States(r * du, v * du / tu, y[:, 6] * m0, (u * t_max)[:, None] * d,
                      kepler_step(np.linalg.norm(r, axis=1), 1.0, max_step, tu))

    edges = [segs[0][0]] + [s[1] for s in segs]
    throttles = [thr for a, b, thr, _ in e.segments if b > a]
    leg = Leg("transfer", pieces(edges, throttles), evaluate, lambda t: np.asarray(t) / tu)
    comments = [f"Paper 000 transfer re-propagated from the record's chi (MEE, heyoka at "
                f"{tol:g}); 1 TU = {tu:.10g} s, 1 DU = {du:.10g} km.",
                f"Mass (not part of OEM): m0 {m0:g} kg, m_f {e.x7f * m0:.6f} kg (x7f "
                f"{e.x7f:.8f}); T_max {t_max:g} N. Mass and thrust per state: the CSV export."]
    return Source([leg], epoch0_ns, "t_tu", comments)


# ---- paper 001, interplanetary ------------------------------------------------------------

def _node_name(node: dict) -> str:
    return node.get("body") or node.get("type", "node").replace("_", " ")


def _two_body_leg(rec, k, t_dep, frame, scaling, prop):
    """Leg k of a two-body record: (Leg, final mass kg, switches)."""
    leg = rec["legs"][k]
    if leg.get("control", "bang_bang") != "bang_bang":
        raise ExportError(f"legs[{k}].control: {leg.get('control')!r}; only bang-bang "
                          f"solutions are exported")
    y0 = np.concatenate([scaling.state_to_internal(leg["x0"]),
                         scaling.costate_to_internal(leg["lambda0"])])
    tf = (leg["t1_mjd2000"] - leg["t0_mjd2000"]) * DAY_S / scaling.tu_s
    pr = prop.propagate(y0, tf)
    if not pr.ok:
        raise ExportError(f"legs[{k}]: does not propagate ({pr.status.name})")
    offset_s = (leg["t0_mjd2000"] - t_dep) * DAY_S
    # the last edge the way the next leg's offset is computed, so that the two touch exactly
    edges = [offset_s + t * scaling.tu_s for t in [0.0, *pr.switch_times]] + [
        (leg["t1_mjd2000"] - t_dep) * DAY_S]
    u = [pr.initial_throttle if j % 2 == 0 else 1.0 - pr.initial_throttle
         for j in range(len(edges) - 1)]
    thrust_n = rec["spacecraft"]["thrust_n"]
    bias = frame_bias_matrix() if frame.key == "eme2000" else None
    max_step = MAX_STEP_S["two_body_cartesian"]

    def evaluate(t_s, thr):
        tg = _clip((np.asarray(t_s) - offset_s) / scaling.tu_s, 0.0, tf)
        y = prop.propagate(y0, tf, t_grid=tg).y_grid
        r, v = y[:, 0:3] * scaling.length_km, y[:, 3:6] * scaling.vu_km_s
        thrust = (thr * thrust_n)[:, None] * _unit(-y[:, 10:13])
        h = kepler_step(np.linalg.norm(r, axis=1), rec["mu_sun_km3_s2"], max_step)
        if bias is not None:
            r, v, thrust = r @ bias.T, v @ bias.T, thrust @ bias.T
        return States(r, v, y[:, 6] * scaling.mass_kg, thrust, h)

    nodes = rec["nodes"]
    label = f"leg {k + 1}: {_node_name(nodes[k])} -> {_node_name(nodes[k + 1])}"
    out = Leg(label, pieces(edges, u), evaluate, lambda t: t_dep + np.asarray(t) / DAY_S)
    return out, float(pr.y[6] * scaling.mass_kg), len(pr.switch_times)


def _stay_leg(rec, node, t_dep, frame, m_kg):
    """The stay at a rendezvous body from node["t_mjd2000"] to node["t_leave_mjd2000"]:
    the body's ephemeris, coasting, constant mass."""
    body = node["body"]
    bias = frame_bias_matrix() if frame.key == "eme2000" else np.eye(3)
    t0, t1 = (node["t_mjd2000"] - t_dep) * DAY_S, (node["t_leave_mjd2000"] - t_dep) * DAY_S

    def evaluate(t_s, thr):
        sv = [body_state(body, t_dep + t / DAY_S) for t in np.asarray(t_s)]
        r = np.array([np.asarray(s[0], float) for s in sv]) @ bias.T
        v = np.array([np.asarray(s[1], float) for s in sv]) @ bias.T
        n = len(r)
        return States(r, v, np.full(n, m_kg), np.zeros((n, 3)),
                      np.full(n, MAX_STEP_S["two_body_cartesian"]))

    return Leg(f"stay at {body}", pieces([t0, t1], [0.0]), evaluate,
               lambda t: t_dep + np.asarray(t) / DAY_S)


def two_body_source(rec: dict, frame: Frame) -> Source:
    """A two-body chain record (interplanetary.store / multileg keys) as its legs, with the
    stays at interior rendezvous bodies between them; t = 0 at the first leg's t0_mjd2000.

    Raises
    ------
    ExportError
        On a missing key, a leg that is not bang-bang or does not propagate, or a final mass
        other than the record's m_f_kg.
    """
    with _malformed("two-body"):
        sc = rec["spacecraft"]
        mu = float(rec["mu_sun_km3_s2"])
        t_dep = float(rec["legs"][0]["t0_mjd2000"])
        scaling = Scaling(AU_KM, mu, float(sc["m0_kg"]))
        tol = float(rec.get("problem_definition", {}).get("integration_tol", TOL))
        legs, n_sw, m_kg = [], 0, float(sc["m0_kg"])
        for k in range(len(rec["legs"])):
            prop = LegPropagator("two_body", "bang_bang", tol, 1.0,
                                 scaling.thrust(sc["thrust_n"]),
                                 scaling.exhaust_speed(sc["isp_s"], sc["g0_m_s2"]))
            node = rec["nodes"][k]
            if k > 0 and node.get("t_leave_mjd2000", node["t_mjd2000"]) > node["t_mjd2000"]:
                legs.append(_stay_leg(rec, node, t_dep, frame, m_kg))
            leg, m_kg, n = _two_body_leg(rec, k, t_dep, frame, scaling, prop)
            legs.append(leg)
            n_sw += n
    _mass_check("record", m_kg, rec.get("m_f_kg"))
    comments = [
        "Paper 001 heliocentric transfer; each leg re-propagated from the record's x0, "
        f"lambda0 (heyoka at {tol:g}), {n_sw} switches.",
        "Epochs: the record's MJD2000 TDB (JD = MJD2000 + 2451544.5); nodes: " + ", ".join(
            f"{_node_name(n)} {n['t_mjd2000']:.6f}" for n in rec["nodes"]) + ".",
        f"Mass (not part of OEM): m0 {float(sc['m0_kg']):g} kg, m_f {m_kg:.6f} kg; T_max "
        f"{sc['thrust_n']:g} N, Isp {sc['isp_s']:g} s. Mass and thrust per state: the CSV "
        f"export."]
    return Source(legs, ns_from_mjd2000(t_dep), "t_mjd2000", comments)


# ---- paper 001, CR3BP ---------------------------------------------------------------------

def _cr3bp_frame(frame, mu, c: SystemConstants):
    """(t_s from departure, r, v, thrust in the synodic frame [L, L/TU, N]) -> export frame
    [km, km/s, N]."""
    def to_frame(t_s, r, v, thrust):
        if frame.key == "synodic":
            return r * c.length_km, v * c.speed_km_s, thrust
        theta = np.asarray(t_s, float) / c.time_s
        ri, vi = synodic_to_inertial(theta, r, v, mu)
        return ri * c.length_km, vi * c.speed_km_s, rotate_z(theta, thrust)
    return to_frame


def _cr3bp_step(r, mu, c: SystemConstants) -> np.ndarray:
    """kepler_step about the Earth and the Moon, the smaller [s]."""
    d_e = np.linalg.norm(r - np.array([-mu, 0.0, 0.0]), axis=1)
    d_m = np.linalg.norm(r - np.array([1.0 - mu, 0.0, 0.0]), axis=1)
    h = MAX_STEP_S["cr3bp"]
    return np.minimum(kepler_step(d_e, 1.0 - mu, h, c.time_s), kepler_step(d_m, mu, h, c.time_s))


def _spiral_leg(rec, sc, c, to_frame, t_dep_tu):
    """The GTO departure's spiral: maximum thrust along the synodic velocity (eq. 42), from
    t_dep_tu to the first leg's start [record TU]."""
    sp = rec["spiral"]
    dur = float(sp["duration"])
    mu = c.mu
    s = cr3bp_spiral.propagate(sp["state0"], dur, mu, c.thrust(sc), c.exhaust_velocity(sc))
    m0 = float(sp["m0_kg"])

    def evaluate(t_s, thr):
        y = np.array([s.state(t) for t in _clip(np.asarray(t_s) / c.time_s, 0.0, dur)])
        thrust = (thr * sc.thrust_n)[:, None] * _unit(y[:, 3:6])
        r, v, f = to_frame(t_s, y[:, 0:3], y[:, 3:6], thrust)
        return States(r, v, y[:, 6] * m0, f, _cr3bp_step(y[:, 0:3], mu, c))

    end = s.state(dur)
    gap = float(np.max(np.abs(end[:6] - np.asarray(rec["legs"][0]["x0"][:6], float))))
    if not gap < SPIRAL_TOL_LU:
        raise ExportError(f"spiral: ends {gap:.2e} L from the first leg's start")
    return Leg("spiral (maximum thrust along the synodic velocity)",
               pieces([0.0, dur * c.time_s], [1.0]), evaluate,
               lambda t: np.asarray(t) / c.time_s + t_dep_tu)


def _cr3bp_leg(rec, k, solver, sc, c, to_frame, t_dep_tu):
    """Shooting segment k of a CR3BP record: (Leg, final mass kg, switches)."""
    leg = rec["legs"][k]
    if leg.get("law", "bang_bang") != "bang_bang":
        raise ExportError(f"legs[{k}].law: {leg.get('law')!r}; only bang-bang solutions are "
                          f"exported")
    m0 = sc.m0_kg
    x0 = np.array(leg["x0"], float)
    x0[6] /= m0
    z = np.array(leg["lambda0"], float)
    z[:6] /= m0                          # the record's costates are those of J in kg
    tof = float(leg["t1"]) - float(leg["t0"])
    pr = solver.propagate(x0, z, tof, "bang_bang")
    if not pr.ok:
        raise ExportError(f"legs[{k}]: does not propagate ({pr.status.name})")
    offset_s = (float(leg["t0"]) - t_dep_tu) * c.time_s
    edges = [offset_s + t * c.time_s for t in [0.0, *pr.switch_times, tof]]
    u = [pr.initial_throttle if j % 2 == 0 else 1.0 - pr.initial_throttle
         for j in range(len(edges) - 1)]
    mu = c.mu

    def evaluate(t_s, thr):
        tg = _clip((np.asarray(t_s) - offset_s) / c.time_s, 0.0, tof)
        y = solver.propagate(x0, z, tof, "bang_bang", t_grid=tg).y_grid
        thrust = (thr * sc.thrust_n)[:, None] * _unit(-y[:, 10:13])
        r, v, f = to_frame(t_s, y[:, 0:3], y[:, 3:6], thrust)
        return States(r, v, y[:, 6] * m0, f, _cr3bp_step(y[:, 0:3], mu, c))

    n = len(rec["legs"])
    label = "transfer" if n == 1 else f"shooting segment {k + 1} of {n}"
    out = Leg(label, pieces(edges, u), evaluate,
              lambda t: np.asarray(t) / c.time_s + t_dep_tu)
    return out, float(pr.y[6] * m0), len(pr.switch_times)


def cr3bp_source(rec: dict, frame: Frame, epoch0_ns: int) -> Source:
    """A CR3BP record (cr3bp.store keys) as its spiral (if any) and shooting segments, t = 0
    at the departure (the spiral's start, else the first leg's).

    Raises
    ------
    ExportError
        On a missing key, a segment that is not bang-bang or does not propagate, or a final
        mass other than the record's m_f_kg.
    """
    with _malformed("CR3BP"):
        s = rec["spacecraft"]
        sc = Spacecraft(m0_kg=float(s["m0_kg"]), thrust_n=float(s["thrust_n"]),
                        isp_s=float(s["isp_s"]), g0_m_s2=float(s["g0_m_s2"]))
        c = SystemConstants(mu=float(rec["mu"]), length_km=float(rec["length_unit_km"]),
                            time_s=float(rec["time_unit_s"]),
                            name=rec.get("time_unit_name", "custom"))
        to_frame = _cr3bp_frame(frame, c.mu, c)
        solver = LegSolver(sc, c, tol=TOL)
        # the departure: the spiral's start, else the first leg's
        t_dep_tu = float(rec["legs"][0]["t0"]) - (float(rec["spiral"]["duration"])
                                                  if rec.get("spiral") else 0.0)
        legs = [_spiral_leg(rec, sc, c, to_frame, t_dep_tu)] if rec.get("spiral") else []
        n_sw, m_kg = 0, sc.m0_kg
        for k in range(len(rec["legs"])):
            leg, m_kg, n = _cr3bp_leg(rec, k, solver, sc, c, to_frame, t_dep_tu)
            legs.append(leg)
            n_sw += n
    _mass_check("record", m_kg, rec.get("m_f_kg"))
    dep, arr = rec.get("departure", {}), rec.get("arrival", {})
    comments = [
        f"Paper 001 Earth-Moon CR3BP transfer ({dep.get('type', '?')} -> "
        f"{arr.get('libration_point', '')} {arr.get('type', '?')}); re-propagated from the "
        f"record (heyoka at {TOL:g}), {n_sw} switches.",
        f"CR3BP: mu {c.mu:.17g}, L {c.length_km:.10g} km, TU {c.time_s:.14g} s "
        f"({c.name}); t_tu is the record's time (the spiral, if any, before 0).",
        f"Mass (not part of OEM): m0 {sc.m0_kg:g} kg, m_f {m_kg:.6f} kg; T_max "
        f"{sc.thrust_n:g} N, Isp {sc.isp_s:g} s. Mass and thrust per state: the CSV export."]
    if "dv0_km_s" in dep:
        comments.append(f"The first state includes the departure impulse of "
                        f"{float(dep['dv0_km_s']):.6f} km/s.")
    return Source(legs, epoch0_ns, "t_tu", comments)


def mee_default_problem(name: str):
    """Paper 000's built-in problem `name` (equinoctial.cases), or None."""
    for d in equinoctial_cases.catalogue_entries():
        if d["name"] == name:
            return problem_from_dict(d)
    return None
