"""Shared by the CR3BP tests: a reference CR3BP with its own equations (scipy's DOP853, not
the heyoka systems), the check of a stored CR3BP solution against it, and the stored GTO
case's problem and unknowns."""
import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orbit_opt.cr3bp import EARTH_MOON, resume, store
from orbit_opt.cr3bp.definition import to_definition
from orbit_opt.cr3bp.gto import GtoToHaloProblem

# ---- the reference CR3BP and the stored-solution check

MU = EARTH_MOON.mu


# --------------------------------------------------------------------- independent reference

def ref_units(sol):
    L, TU = sol["length_unit_km"], sol["time_unit_s"]
    s = sol["spacecraft"]
    T = s["thrust_n"] / (L * 1000.0 / TU ** 2)          # kg L / TU^2
    c = s["isp_s"] * s["g0_m_s2"] / 1000.0 / (L / TU)   # L / TU
    return T, c


def ref_gravity(r, mu):
    x, y, z = r
    d1 = np.array([x + mu, y, z])
    d2 = np.array([x - 1.0 + mu, y, z])
    r1, r2 = np.linalg.norm(d1), np.linalg.norm(d2)
    g = np.array([x, y, 0.0]) - (1 - mu) * d1 / r1 ** 3 - mu * d2 / r2 ** 3
    G = (np.diag([1.0, 1.0, 0.0])
         - (1 - mu) * (np.eye(3) / r1 ** 3 - 3.0 * np.outer(d1, d1) / r1 ** 5)
         - mu * (np.eye(3) / r2 ** 3 - 3.0 * np.outer(d2, d2) / r2 ** 5))
    return g, G


def ref_jacobi(s, mu):
    x, y, z = s[:3]
    r1 = math.sqrt((x + mu) ** 2 + y ** 2 + z ** 2)
    r2 = math.sqrt((x - 1 + mu) ** 2 + y ** 2 + z ** 2)
    return x * x + y * y + 2 * (1 - mu) / r1 + 2 * mu / r2 - float(np.dot(s[3:6], s[3:6]))


def ref_rho(y, c):
    return 1.0 - c * np.linalg.norm(y[10:13]) / y[6] - y[13]


def ref_rhs(t, y, mu, T, c, u):
    r, v, m = y[0:3], y[3:6], y[6]
    lr, lv = y[7:10], y[10:13]
    g, G = ref_gravity(r, mu)
    lvn = np.linalg.norm(lv)
    a = g + np.array([2 * v[1], -2 * v[0], 0.0]) - (T * u / m) * lv / lvn
    dlr = -G.T @ lv
    dlv = -lr - np.array([-2 * lv[1], 2 * lv[0], 0.0])
    return np.concatenate([v, a, [-T * u / c], dlr, dlv, [-T * u * lvn / m ** 2]])


def ref_propagate(sol, max_step=2e-3, leg_index=0):
    """(y(t1), switch times) of one stored leg; events on rho, bounded steps."""
    mu = sol["mu"]
    T, c = ref_units(sol)
    leg = sol["legs"][leg_index]
    y = np.array(leg["x0"] + leg["lambda0"], float)
    t, t1 = leg["t0"], leg["t1"]
    u = 1.0 if ref_rho(y, c) < 0 else 0.0
    switches = []
    while t < t1:
        def ev(tt, yy, *a):
            return ref_rho(yy, c)
        ev.terminal = True
        ev.direction = 1.0 if u == 1.0 else -1.0
        out = solve_ivp(ref_rhs, (t, t1), y, method="DOP853", rtol=1e-12, atol=1e-13,
                        max_step=max_step, events=ev, args=(mu, T, c, u))
        if out.status == 1 and len(out.t_events[0]):
            t, y = float(out.t_events[0][0]), out.y_events[0][0]
            switches.append(t)
            u = 1.0 - u
            continue
        t, y = float(out.t[-1]), out.y[:, -1]
    return y, switches


def ref_propagate_legs(sol, max_step=2e-3):
    """(y(t_end), switch times, worst node mismatch) over all stored legs (one per shooting
    segment): each leg from its own x0, lambda0; the mismatch between a leg's end and the
    next one's start is relative to each component's scale (state 1, costates max |lambda|)."""
    ys, sws, worst = None, [], 0.0
    for k in range(len(sol["legs"])):
        y, sw = ref_propagate(sol, max_step, k)
        sws += sw
        if k + 1 < len(sol["legs"]):
            nxt = sol["legs"][k + 1]
            assert nxt["t0"] == sol["legs"][k]["t1"]
            y1 = np.array(nxt["x0"] + nxt["lambda0"], float)
            scale = np.r_[np.ones(6), y1[6], np.full(7, max(1.0, np.max(np.abs(y1[7:]))))]
            worst = max(worst, float(np.max(np.abs(y - y1) / scale)))
        ys = y
    return ys, sws, worst


def ref_spiral(sol, tau):
    """[r, v, m kg] after tau TU of maximum thrust along the synodic velocity (eq. 42) from
    the stored spiral state0 with the stored m0, by DOP853 on equations typed here."""
    mu = sol["mu"]
    T, c = ref_units(sol)

    def f(t, s):
        v, m = s[3:6], s[6]
        a = ref_gravity(s[:3], mu)[0] + np.array([2 * s[4], -2 * s[3], 0.0]) \
            + (T / m) * v / np.linalg.norm(v)
        return np.concatenate([v, a, [-T / c]])
    sp = sol["spiral"]
    s0 = np.array(sp["state0"] + [sp["m0_kg"]], float)
    out = solve_ivp(f, (0.0, tau), s0, method="DOP853", rtol=1e-13, atol=1e-14)
    return out.y[:, -1]


def ref_halo_state(sol, tau):
    """Arrival halo point: ballistic DOP853 from the stored halo_state0 over tau."""
    a = sol["arrival"]
    tau = tau % a["halo_period"]
    s0 = np.array(a["halo_state0"], float)
    if tau == 0:
        return s0
    out = solve_ivp(lambda t, s: np.concatenate(
        [s[3:6], ref_gravity(s[:3], sol["mu"])[0] + np.array([2 * s[4], -2 * s[3], 0.0])]),
        (0, tau), s0, method="DOP853", rtol=1e-13, atol=1e-14)
    return out.y[:, -1]


def stored(case):
    path = store.solution_path(case)
    if not os.path.exists(path):
        pytest.skip(f"{path} not stored")
    return store.load(case)


# ------------------------------------------------------------------------- stored solutions

def without_kick(sol, dep, r, v_in):
    """(inertial velocity before the departure's kick, unit u, dv [L/TU]): the record's
    dv0_km_s u subtracted, u checked against (alpha0, delta0) in the frame of the velocity
    before the kick (u_t), the radius (u_r) and their normal."""
    u = np.array(dep["dv0_direction"]["unit"])
    dv = dep["dv0_km_s"] * sol["time_unit_s"] / sol["length_unit_km"]
    assert 0 <= dep["dv0_km_s"] <= 5.0 and np.linalg.norm(u) == pytest.approx(1.0)
    v_in = v_in - dv * u
    u_r, u_t = r / np.linalg.norm(r), v_in / np.linalg.norm(v_in)
    a, d = dep["dv0_direction"]["alpha0"], dep["dv0_direction"]["delta0"]
    assert np.allclose(u, math.cos(d) * (math.cos(a) * u_t + math.sin(a) * u_r)
                       + math.sin(d) * np.cross(u_r, u_t), atol=1e-12)
    return v_in, u, dv


def check_stored(case, pos_tol=1e-7, vel_tol=1e-6):
    """case: a stored solution's name, or a record (store.build_record's dict)."""
    sol = stored(case) if isinstance(case, str) else case
    assert sol["dynamics"] == "cr3bp"
    assert sol["mu"] == pytest.approx(MU, abs=0)
    leg = sol["legs"][0]
    m0 = sol["spacecraft"]["m0_kg"]
    # departure on its orbit
    dep = sol["departure"]
    x0 = np.array(leg["x0"][:6])
    if dep["type"] == "gto":
        # the GTO perigee: radius R_E + h_p from the Earth, in the Earth-Moon plane at angle
        # omega from the x axis, inertial velocity normal to it with the GTO's vis-viva speed
        mu, L = sol["mu"], sol["length_unit_km"]
        s0 = np.array(dep["state"], float)
        r = s0[:3] - np.array([-mu, 0, 0])
        v_in = s0[3:6] + np.array([-r[1], r[0], 0.0])
        if "dv0_km_s" in dep:
            # initial kick at the perigee (sections 5.4.1-5.4.2): the spiral starts from the
            # perigee state + dv0 u; the geometry below is the one of the state before it
            v_in, u, dv = without_kick(sol, dep, r, v_in)
            before = np.array(dep["gto_perigee_state"], float)
            assert np.allclose(before[:3], s0[:3], rtol=0, atol=0)
            assert np.allclose(before[3:6], s0[3:6] - dv * u, rtol=0, atol=1e-14)
            assert abs(v_in[2]) < 1e-15
            v_in[2] = 0.0
        rp = (dep["r_earth_km"] + dep["perigee_altitude_km"]) / L
        ra = dep["apogee_radius_km"] / L
        assert dep["perigee_altitude_km"] > 0
        assert np.linalg.norm(r) == pytest.approx(rp, rel=1e-13)
        assert r[2] == 0.0 and v_in[2] == 0.0 and np.dot(r, v_in) == pytest.approx(0, abs=1e-14)
        assert math.atan2(r[1], r[0]) % (2 * math.pi) == pytest.approx(dep["omega"], abs=1e-12)
        assert np.linalg.norm(v_in) ** 2 == pytest.approx(
            (1 - mu) * (2 / rp - 2 / (rp + ra)), rel=1e-13)
        assert np.cross(r, v_in)[2] > 0                           # prograde
        # the spiral: from that perigee with m0, maximum thrust along v, to the leg's start
        sp = sol["spiral"]
        assert np.array_equal(sp["state0"], dep["state"]) and sp["m0_kg"] == m0
        T, c = ref_units(sol)
        assert leg["x0"][6] == pytest.approx(m0 - T / c * sp["duration"], rel=1e-12)
        s_end = ref_spiral(sol, sp["duration"])
        # DOP853 at rtol 1e-13 over the ~60 revolutions: 1.0e-8 measured on the stored
        # 13.14 TU spiral
        assert np.max(np.abs(s_end[:6] - x0)) < 3e-8, s_end[:6] - x0
        assert s_end[6] == pytest.approx(leg["x0"][6], rel=1e-12)
    else:
        assert leg["x0"][6] == m0
        assert np.allclose(x0, dep["state"], atol=1e-14)
    if dep["type"] == "halo":
        hs = dict(sol, arrival=dep)
        assert np.allclose(ref_halo_state(hs, dep["tau_h"]), x0, atol=1e-9)
    elif dep["type"] == "circular":
        r = x0[:3] - np.array([-sol["mu"], 0, 0])
        v_in = x0[3:6] + np.array([-r[1], r[0], 0.0])
        if "dv0_km_s" in dep:
            # initial kick (section 5.4.1): x0's velocity = circular velocity + dv0 u
            v_in = without_kick(sol, dep, r, v_in)[0]
        assert np.linalg.norm(r) * sol["length_unit_km"] == pytest.approx(dep["r0_km"],
                                                                           rel=1e-12)
        assert np.dot(r, v_in) == pytest.approx(0.0, abs=1e-13)
        assert np.linalg.norm(v_in) ** 2 * np.linalg.norm(r) == pytest.approx(
            1 - sol["mu"], rel=1e-12)
    y, sw, node_gap = ref_propagate_legs(sol)
    assert node_gap < 1e-8, node_gap                           # shooting segments join up
    arr = sol["arrival"]
    xf = ref_halo_state(sol, arr["tau_h"])
    assert np.max(np.abs(y[0:3] - xf[0:3])) < pos_tol, y[0:3] - xf[0:3]
    assert np.max(np.abs(y[3:6] - xf[3:6])) < vel_tol, y[3:6] - xf[3:6]
    assert abs(y[13]) < 1e-7                                 # lambda_m(tf) = 0
    assert y[6] == pytest.approx(sol["m_f_kg"], abs=1e-6)    # m_f
    assert len(sw) == len(sol["switch_times"])
    assert np.allclose(sw, sol["switch_times"], atol=1e-6)
    return sol, y

# ---- the stored GTO case


def stored_gto():
    path = store.solution_path("gto-l1halo")
    if not os.path.exists(path):
        pytest.skip("no stored GTO -> L1 solution")
    return store.load("gto-l1halo")


def problem_of(rec):
    """The stored GTO record's problem with its omega fixed (chi = TOF, tau_s, tau_h), the
    base of the kick studies whatever mode the record was solved in."""
    return resume.gto_problem(rec, fixed_omega=True)


z_of = resume.unknowns


# ------------------------------------------------------------------------------ validation

def gto_def(problem=None, **edits):
    """A GTO definition (default: the paper's case named user-gto) with edits: a__b=v sets
    d[a][b] = v."""
    d = to_definition(problem or GtoToHaloProblem(name="user-gto"))
    for path, v in edits.items():
        node = d
        keys = path.split("__")
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = v
    return d
