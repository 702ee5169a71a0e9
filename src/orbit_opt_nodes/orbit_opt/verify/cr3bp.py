"""Independent check of a CR3BP solution record (store.py format) before the pipeline accepts it.

Hand-written CR3BP state and costate equations (eqs. 1, 31-34, 39-41; the units of store.py:
costates scaled so J = m0 - m_f is in kg) integrated by scipy's DOP853 with the switching
function as events. It shares nothing with the heyoka propagation that produced the record
(like verify/interplanetary.py for the two-body case), so an evaluator's record is accepted
only if this propagation reaches the same halo point with the same mass and switches.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

POS_TOL_LU = 1e-7        # ~0.04 km
VEL_TOL_VU = 1e-6        # ~1 mm/s
LAMBDA_M_TOL = 1e-7
MASS_TOL_KG = 1e-6
SWITCH_TOL_TU = 1e-6
SWITCH_GUARD_TU = 1e-9   # ~0.4 ms: no switch event this soon after a switch (see propagate)
NODE_TOL = 1e-8          # relative gap between consecutive shooting segments
SPIRAL_TOL_LU = 1e-7     # re-propagated spiral end vs the leg's start (~60 revolutions)


def _units(rec):
    L, TU = rec["length_unit_km"], rec["time_unit_s"]
    s = rec["spacecraft"]
    T = s["thrust_n"] / (L * 1000.0 / TU ** 2)          # kg L / TU^2
    c = s["isp_s"] * s["g0_m_s2"] / 1000.0 / (L / TU)   # L / TU
    return T, c


def gravity(r, mu):
    """The CR3BP's position-dependent acceleration g1(r) (eq. 31) and its Jacobian G1 (eq. 39).

    Parameters
    ----------
    r : array (3,)
        Synodic position [L].
    mu : float
        The mass parameter.

    Returns
    -------
    g : array (3,)
        g1(r) [L/TU^2] (the Coriolis term g2 is added by the caller).
    G : array (3, 3)
        dg1/dr.
    """
    x, y, z = r
    d1 = np.array([x + mu, y, z])
    d2 = np.array([x - 1.0 + mu, y, z])
    r1, r2 = math.sqrt(d1 @ d1), math.sqrt(d2 @ d2)
    g = np.array([x, y, 0.0]) - (1 - mu) * d1 / r1 ** 3 - mu * d2 / r2 ** 3
    G = (np.diag([1.0, 1.0, 0.0])
         - (1 - mu) * (np.eye(3) / r1 ** 3 - 3.0 * np.outer(d1, d1) / r1 ** 5)
         - mu * (np.eye(3) / r2 ** 3 - 3.0 * np.outer(d2, d2) / r2 ** 5))
    return g, G


def _rho(y, c):
    return 1.0 - c * math.sqrt(y[10:13] @ y[10:13]) / y[6] - y[13]


def _rhs(t, y, mu, T, c, u):
    v, m = y[3:6], y[6]
    lr, lv = y[7:10], y[10:13]
    g, G = gravity(y[0:3], mu)
    lvn = math.sqrt(lv @ lv)
    a = g + np.array([2 * v[1], -2 * v[0], 0.0]) - (T * u / m) * lv / lvn
    dlr = -G.T @ lv
    dlv = -lr - np.array([-2 * lv[1], 2 * lv[0], 0.0])
    return np.concatenate([v, a, [-T * u / c], dlr, dlv, [-T * u * lvn / m ** 2]])


def propagate(rec, max_step_tu: float = 5e-3, t_grid=None, leg_index: int = 0):
    """(y(t1) (14), switch times [TU], samples (len(t_grid), 14) or None) of one of the
    record's legs, bang-bang with the throttle from the sign of rho, switches as DOP853
    events.

    Parameters
    ----------
    rec : dict
        A CR3BP record (cr3bp.store format).
    max_step_tu : float, optional
        DOP853's largest step [TU].
    t_grid : array, optional
        Sample times [TU].
    leg_index : int, optional
        Which of rec["legs"].

    Returns
    -------
    y : array (14,)
        [r, v, m kg, lambda] at the leg's t1.
    switches : list of float
        Switch times [TU].
    samples : list or None
        (t, state, throttle) at t_grid.
    """
    mu = rec["mu"]
    T, c = _units(rec)
    leg = rec["legs"][leg_index]
    y = np.array(leg["x0"] + leg["lambda0"], float)
    t, t1 = float(leg["t0"]), float(leg["t1"])
    u = 1.0 if _rho(y, c) < 0 else 0.0
    switches, grid = [], []
    tg = None if t_grid is None else np.asarray(t_grid, float)
    guard = 0.0
    while t < t1:
        def ev(tt, yy, *a):
            return _rho(yy, c)
        ev.terminal = True
        ev.direction = 1.0 if u == 1.0 else -1.0
        dense = tg is not None
        # just after a switch rho is zero to round-off: where the arc grazes rho = 0 (an arc
        # being born, rho' ~ 0) that noise reads as the next crossing and would switch back
        # at once, losing the arc; so the first SWITCH_GUARD_TU after a switch has no events
        t_stop = min(t1, t + guard) if guard > 0.0 else t1
        out = solve_ivp(_rhs, (t, t_stop), y, method="DOP853", rtol=1e-12, atol=1e-13,
                        max_step=max_step_tu, events=None if guard > 0.0 else ev,
                        args=(mu, T, c, u), dense_output=dense)
        guard = 0.0
        t_end = float(out.t_events[0][0]) if out.status == 1 and len(out.t_events[0]) \
            else float(out.t[-1])
        if dense:
            sel = tg[(tg >= t) & ((tg < t_end) | ((t_end >= t1) & (tg <= t1)))]
            grid += [(float(tt), out.sol(tt), u) for tt in sel]
        if out.status == 1 and len(out.t_events[0]):
            t, y = t_end, out.y_events[0][0]
            switches.append(t)
            u = 1.0 - u
            guard = SWITCH_GUARD_TU
            if len(switches) > 500:
                break
            continue
        if out.status != 0:
            break
        t, y = t_end, out.y[:, -1]
    return y, switches, grid if tg is not None else None


def propagate_legs(rec, max_step_tu: float = 5e-3):
    """(y at the end of the last leg, switch times, worst node gap) over all legs (one per
    shooting segment), each from its own x0, lambda0; the gap between a leg's end and the
    next leg's start is relative (state 1, costates max(1, |lambda|)).

    Parameters
    ----------
    rec : dict
        A CR3BP record.
    max_step_tu : float, optional
        DOP853's largest step [TU].

    Returns
    -------
    y : array (14,)
        The state at the last leg's end.
    switches : list of float
        All switch times [TU].
    gap : float
        The worst relative gap between consecutive legs (1 where their epochs differ).
    """
    y, sws, gap = None, [], 0.0
    legs = rec["legs"]
    for k in range(len(legs)):
        y, sw, _ = propagate(rec, max_step_tu, leg_index=k)
        sws += sw
        if k + 1 < len(legs):
            y1 = np.array(legs[k + 1]["x0"] + legs[k + 1]["lambda0"], float)
            scale = np.r_[np.ones(6), y1[6], np.full(7, max(1.0, np.max(np.abs(y1[7:]))))]
            gap = max(gap, float(np.max(np.abs(y - y1) / scale)))
            if legs[k + 1]["t0"] != legs[k]["t1"]:
                gap = max(gap, 1.0)
    return y, sws, gap


def spiral_path(rec, t_eval=None, rtol: float = 1e-13, atol: float = 1e-14):
    """solve_ivp's solution of the record's spiral: maximum thrust along the synodic
    velocity (eq. 42) from spiral.state0 with spiral.m0_kg over spiral.duration, states
    [r, v, m kg] (at t_eval if given).

    Parameters
    ----------
    rec : dict
        A CR3BP record with a "spiral" entry.
    t_eval : array, optional
        Output times [TU].
    rtol, atol : float, optional
        DOP853's tolerances.

    Returns
    -------
    OdeResult
        scipy's solution (y: 7 rows).
    """
    mu = rec["mu"]
    T, c = _units(rec)
    sp = rec["spiral"]

    def f(t, s):
        v, m = s[3:6], s[6]
        g = gravity(s[:3], mu)[0]
        a = g + np.array([2 * v[1], -2 * v[0], 0.0]) + (T / m) * v / math.sqrt(v @ v)
        return np.concatenate([v, a, [-T / c]])
    s0 = np.array(list(sp["state0"]) + [sp["m0_kg"]], float)
    return solve_ivp(f, (0.0, float(sp["duration"])), s0, method="DOP853", rtol=rtol,
                     atol=atol, t_eval=t_eval)


def spiral_end(rec):
    """[r, v, m kg] at the end of the record's spiral (spiral_path).

    Parameters
    ----------
    rec : dict
        A CR3BP record with a "spiral" entry.

    Returns
    -------
    array (7,)
        [r, v] (synodic, nondimensional), m [kg].
    """
    return spiral_path(rec).y[:, -1]


def _ballistic(s0, tau, mu):
    if tau == 0:
        return np.asarray(s0, float)
    out = solve_ivp(lambda t, s: np.concatenate(
        [s[3:6], gravity(s[:3], mu)[0] + np.array([2 * s[4], -2 * s[3], 0.0])]),
        (0, tau), np.asarray(s0, float), method="DOP853", rtol=1e-13, atol=1e-14)
    return out.y[:, -1]


def halo_point(rec, side: str):
    """The record's departure/arrival halo point, propagated ballistically from its
    halo_state0 over tau_h (mod the period).

    Parameters
    ----------
    rec : dict
        A CR3BP record.
    side : str
        "departure" or "arrival".

    Returns
    -------
    array (6,)
        The halo point (synodic, nondimensional).
    """
    h = rec[side]
    return _ballistic(h["halo_state0"], float(h["tau_h"]) % float(h["halo_period"]), rec["mu"])


def _kick(rec, r, v_in, unkicked="circular_state", required=False):
    """(impulse vector [L/TU], reasons) of a departure with an initial kick (circular, or at
    a GTO perigee): the record's unit vector times dv0_km_s; the unit vector must be the one
    (alpha0, delta0) give in the local frame of the velocity v_in - impulse (u = cos d
    (cos a u_t + sin a u_r) + sin d u_h, u_h = u_r x u_t), which must be normal to the
    radius (circular orbit, perigee). `unkicked`: the record's state before the kick, which
    must equal the departure state minus the impulse (required: its absence is a reason)."""
    dep = rec["departure"]
    dv = float(dep["dv0_km_s"]) * rec["time_unit_s"] / rec["length_unit_km"]
    u = np.asarray(dep["dv0_direction"]["unit"], float)
    why = []
    if not 0.0 <= dep["dv0_km_s"] <= 5.0:
        why.append(f"dv0_km_s = {dep['dv0_km_s']} outside [0, 5] km/s")
    if abs(np.linalg.norm(u) - 1.0) > 1e-12:
        why.append("dv0_direction.unit is not a unit vector")
    u_r = r / np.linalg.norm(r)
    v_c = v_in - dv * u
    u_t = v_c / np.linalg.norm(v_c)
    if abs(u_r @ u_t) > 1e-10:
        why.append("departure velocity minus the impulse is not normal to the radius")
    a, d = dep["dv0_direction"]["alpha0"], dep["dv0_direction"]["delta0"]
    want = math.cos(d) * (math.cos(a) * u_t + math.sin(a) * u_r) + \
        math.sin(d) * np.cross(u_r, u_t)
    if np.max(np.abs(want - u)) > 1e-10:
        why.append("dv0_direction.unit differs from its (alpha0, delta0)")
    if unkicked in dep:
        gap = np.asarray(dep[unkicked], float) - np.asarray(dep["state"], float)
        gap[3:6] += dv * u
        if np.max(np.abs(gap)) > 1e-13:
            why.append(f"departure state != {unkicked.replace('_', ' ')} + impulse")
    elif required:
        why.append(f"departure with a kick but no {unkicked}")
    return dv * u, why


def _gto_perigee(rec) -> list[str]:
    """Reasons the GTO departure's state before any kick is not the perigee of the record's
    GTO: radius R_E + h_p from the Earth at angle omega from the x axis in the Earth-Moon
    plane, inertial velocity normal to it, prograde, with the vis-viva speed of perigee
    radius r_p and apogee radius r_a. A kick (dv0_km_s) is subtracted first (_kick, with
    gto_perigee_state required)."""
    dep = rec["departure"]
    mu, L = rec["mu"], rec["length_unit_km"]
    s = np.array(dep["state"], float)
    r = s[:3] - np.array([-mu, 0.0, 0.0])
    v_in = s[3:6] + np.array([-r[1], r[0], 0.0])
    why = []
    if "dv0_km_s" in dep:
        k, w = _kick(rec, r, v_in, "gto_perigee_state", required=True)
        why += w
        v_in = v_in - k
    rp = (dep["r_earth_km"] + dep["perigee_altitude_km"]) / L
    ra = dep["apogee_radius_km"] / L
    rn, vn = float(np.linalg.norm(r)), float(np.linalg.norm(v_in))
    if not abs(rn - rp) <= 1e-13 * rp:
        why.append(f"GTO perigee radius {rn * L} km != R_E + h_p = {rp * L} km")
    if r[2] != 0.0 or abs(v_in[2]) > 1e-15:
        why.append("GTO perigee state (before the kick) is not in the Earth-Moon plane")
    if not abs(r @ v_in) <= 1e-13 * rn * vn:
        why.append("GTO perigee velocity (before the kick) is not normal to the radius")
    if not np.cross(r, v_in)[2] > 0:
        why.append("GTO is not prograde")
    want = (1.0 - mu) * (2.0 / rp - 2.0 / (rp + ra))
    if not abs(vn ** 2 - want) <= 1e-12 * want:
        why.append(f"GTO perigee speed (before the kick) {vn:.15g} L/TU != vis-viva "
                   f"{math.sqrt(want):.15g}")
    d_om = (math.atan2(r[1], r[0]) - float(dep["omega"]) + math.pi) % (2 * math.pi) - math.pi
    if not abs(d_om) <= 1e-12:
        why.append(f"GTO perigee direction {d_om:.2e} rad off omega")
    return why


def check_record(rec: dict) -> list[str]:
    """Reasons the record does not re-propagate ([] = it does).

    Checks the departure (a halo point, a circular orbit of radius r0_km with its optional
    kick, or a GTO perigee and the re-propagated spiral), that the shooting segments join up
    (NODE_TOL), the arrival on the halo point (POS_TOL_LU, VEL_TOL_VU), lambda_m(tf) = 0
    (LAMBDA_M_TOL), m_f (MASS_TOL_KG) and the switch count and times (SWITCH_TOL_TU).

    Parameters
    ----------
    rec : dict
        A CR3BP solution record (cr3bp.store format: CR3BP units, masses in kg, costates
        scaled so that J = m0 - m_f is in kg).

    Returns
    -------
    list of str
        One plain-words reason per failed check; a missing or malformed key is a reason too
        ("record incomplete (...)"), never an exception.
    """
    why = []
    try:
        if rec.get("dynamics") != "cr3bp":
            return [f"dynamics {rec.get('dynamics')!r} is not cr3bp"]
        leg = rec["legs"][0]
        m0 = rec["spacecraft"]["m0_kg"]
        x0 = np.asarray(leg["x0"][:6], float)
        if rec["departure"].get("type") == "gto":
            sp = rec["spiral"]
            if list(sp["state0"]) != list(rec["departure"]["state"]) or sp["m0_kg"] != m0:
                why.append("spiral does not start at the GTO perigee (+ kick) with m0")
            why += _gto_perigee(rec)
            s_end = spiral_end(rec)
            d = np.max(np.abs(s_end[:6] - x0))
            if not d < SPIRAL_TOL_LU:
                why.append(f"leg start is {d:.2e} off the re-propagated spiral end")
            if not abs(s_end[6] - leg["x0"][6]) < MASS_TOL_KG:
                why.append(f"leg start mass {leg['x0'][6]} kg != spiral end {s_end[6]} kg")
        elif leg["x0"][6] != m0:
            why.append(f"initial mass {leg['x0'][6]} kg != m0 {m0} kg")
        if rec["departure"].get("type") == "halo":
            d = np.max(np.abs(halo_point(rec, "departure") - x0))
            if d > 1e-9:
                why.append(f"departure state is {d:.2e} off its halo point")
        elif rec["departure"].get("type") == "circular":
            mu = rec["mu"]
            r = x0[:3] - np.array([-mu, 0.0, 0.0])
            v_in = x0[3:6] + np.array([-r[1], r[0], 0.0])
            if "dv0_km_s" in rec["departure"]:
                kick = _kick(rec, r, v_in)
                why += kick[1]
                v_in = v_in - kick[0]
            if abs(np.linalg.norm(r) * rec["length_unit_km"] - rec["departure"]["r0_km"]) > 1e-6:
                why.append("departure radius differs from r0_km")
            if abs(np.linalg.norm(v_in) ** 2 * np.linalg.norm(r) - (1 - mu)) > 1e-10:
                why.append("departure speed is not circular")
        y, sw, gap = propagate_legs(rec)
        if not gap < NODE_TOL:
            why.append(f"shooting segments do not join up (gap {gap:.2e})")
        xf = halo_point(rec, "arrival")
        dp, dv = np.max(np.abs(y[0:3] - xf[0:3])), np.max(np.abs(y[3:6] - xf[3:6]))
        if not dp < POS_TOL_LU:
            why.append(f"arrival position off the halo point by {dp:.2e} L")
        if not dv < VEL_TOL_VU:
            why.append(f"arrival velocity off the halo point by {dv:.2e} L/TU")
        if not abs(y[13]) < LAMBDA_M_TOL:
            why.append(f"lambda_m(tf) = {y[13]:.2e}, not 0")
        if not abs(y[6] - rec["m_f_kg"]) < MASS_TOL_KG:
            why.append(f"m_f re-propagated {y[6]:.6f} kg, record {rec['m_f_kg']:.6f} kg")
        if len(sw) != len(rec["switch_times"]):
            why.append(f"{len(sw)} switches re-propagated, record {len(rec['switch_times'])}")
        elif sw and np.max(np.abs(np.subtract(sw, rec["switch_times"]))) > SWITCH_TOL_TU:
            why.append("switch times differ")
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        why.append(f"record incomplete ({type(exc).__name__}: {exc})")
    return why
