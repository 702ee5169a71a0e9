"""Re-check a paper 001 solution record without the code that solved it.

The record's legs are re-propagated by scipy's DOP853 on hand-written state and costate
equations (eqs. 1, 2, 12-14 in km, km/s, kg, s; not the heyoka system), with the bang-bang
throttle switched on the record's own switching function. The record passes when every leg
ends on its node's body (position; velocity too at a rendezvous), the state is continuous
across free points and the mass across every node, the final mass is the reported m_f and
the switches are where it says. The DE manager runs this on an evaluator's route answer
before it can become a result. Bodies of the problem's own (the record's `bodies`, or its
problem_definition's) are registered with the ephemeris before their states are asked.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from orbit_opt.ephemeris import body_state, record_bodies, register_all

POS_KM = 50.0          # 1e-6 of the Earth–Mars distances
VEL_KM_S = 1e-5
MASS_KG = 1e-3


def _rhs(mu, thrust_kn, c_km_s):
    def rho(y):
        return 1.0 - c_km_s * np.linalg.norm(y[10:13]) / y[6] - y[13]

    def f(t, y, u):
        r, v, m, lr, lv = y[0:3], y[3:6], y[6], y[7:10], y[10:13]
        rn, lvn = np.linalg.norm(r), np.linalg.norm(lv)
        acc = -(thrust_kn * u / m) * lv / lvn
        dlr = mu / rn ** 3 * lv - 3 * mu * (r @ lv) / rn ** 5 * r
        return np.concatenate([v, -mu * r / rn ** 3 + acc, [-thrust_kn * u / c_km_s], dlr, -lr,
                               [-thrust_kn * u * lvn / m ** 2]])
    return f, rho


def _leg(f, rho, y, tf_s):
    """Propagate one bang-bang leg; (final state, switch times [s])."""
    t, switches = 0.0, []
    u = 1.0 if rho(y) < 0 else 0.0
    atol = np.array([1e-5] * 3 + [1e-11] * 3 + [1e-10] + [1e-19] * 3 + [1e-13] * 3 + [1e-15])
    while t < tf_s:
        def ev(tt, yy, uu=u):
            return rho(yy)
        ev.terminal = True
        ev.direction = 1.0 if u == 1.0 else -1.0
        s = solve_ivp(f, (t, tf_s), y, method="DOP853", args=(u,), events=ev, rtol=1e-12,
                      atol=atol, max_step=2 * 86400.0)
        if s.status < 0:
            raise ValueError(s.message)
        t, y = s.t[-1], s.y[:, -1]
        if s.status == 1:
            switches.append(t)
            u = 1.0 - u
            t += 1e-6                        # step off the switching surface
            y = y + f(t, y, u) * 1e-6
    return y, switches


def check_record(rec: dict) -> list[str]:
    """What does not hold in a two-body bang-bang record (empty: it re-propagates).

    Tolerances: POS_KM (50 km) on positions, VEL_KM_S (1e-5 km/s) on velocities, MASS_KG
    (1e-3 kg) on masses, 60 s on each reported switch time.

    Parameters
    ----------
    rec : dict
        A two-body solution record (interplanetary.store / multileg.solution_record format:
        km, km/s, kg, MJD2000 epochs, costates of J in kg).

    Returns
    -------
    list of str
        One plain-words reason per failed check; an unreadable record gives one reason
        ("record unreadable: ..."), never an exception.
    """
    try:
        sc, legs, nodes = rec["spacecraft"], rec["legs"], rec["nodes"]
        register_all(record_bodies(rec))
        f, rho = _rhs(float(rec["mu_sun_km3_s2"]), sc["thrust_n"] / 1000.0,
                      sc["isp_s"] * sc["g0_m_s2"] / 1000.0)
        problems, switches = [], []
        if len(nodes) != len(legs) + 1:
            return [f"{len(legs)} legs for {len(nodes)} nodes"]
        if abs(legs[0]["x0"][6] - sc["m0_kg"]) > MASS_KG:
            problems.append(f"leg 1 starts with {legs[0]['x0'][6]:.4f} kg, not m0 {sc['m0_kg']}")
        m_prev = y_prev = None
        for k, leg in enumerate(legs):
            if leg.get("control", "bang_bang") != "bang_bang":
                problems.append(f"leg {k + 1}: control {leg.get('control')!r}, not bang_bang")
            y0 = np.array(leg["x0"] + leg["lambda0"], float)
            if nodes[k].get("body"):
                r_dep = body_state(nodes[k]["body"], leg["t0_mjd2000"])[0]
                if np.linalg.norm(y0[0:3] - r_dep) > POS_KM:
                    problems.append(f"leg {k + 1} does not start at {nodes[k]['body']}")
            elif y_prev is not None and (np.linalg.norm(y0[0:3] - y_prev[0:3]) > POS_KM or
                                         np.linalg.norm(y0[3:6] - y_prev[3:6]) > VEL_KM_S):
                problems.append(f"state jumps at free point {k + 1}")
            if m_prev is not None and abs(y0[6] - m_prev) > MASS_KG:
                problems.append(f"mass jumps {m_prev - y0[6]:+.4f} kg at node {k + 1}")
            y, sw = _leg(f, rho, y0, (leg["t1_mjd2000"] - leg["t0_mjd2000"]) * 86400.0)
            switches += [leg["t0_mjd2000"] + t / 86400.0 for t in sw]
            node = nodes[k + 1]
            if node.get("body"):
                r_b, v_b, _ = body_state(node["body"], leg["t1_mjd2000"])
                miss = np.linalg.norm(y[0:3] - r_b)
                if miss > POS_KM:
                    problems.append(f"leg {k + 1} misses {node['body']} by {miss:.1f} km")
                if node["type"] == "rendezvous" and np.linalg.norm(y[3:6] - v_b) > VEL_KM_S:
                    problems.append(f"leg {k + 1} arrives at {node['body']} "
                                    f"{np.linalg.norm(y[3:6] - v_b):.2e} km/s off its velocity")
            m_prev, y_prev = y[6], y
        if abs(m_prev - rec["m_f_kg"]) > MASS_KG:
            problems.append(f"final mass {m_prev:.4f} kg, reported m_f {rec['m_f_kg']:.4f} kg")
        reported = rec.get("switch_times_mjd2000")
        if reported is not None and (len(reported) != len(switches) or not np.allclose(
                reported, switches, atol=60.0 / 86400.0)):
            problems.append(f"{len(switches)} switches re-propagated, {len(reported)} reported")
        return problems
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        return [f"record unreadable: {exc!r}"]
