"""Independent references for the exports (tests/core/views/test_export.py and the examples'
pipeline test): each record re-propagated by scipy's DOP853 on equations typed here, sharing
nothing with the solvers or the writer, and the OEM read back by the PyPI `oem` package."""
import math

import erfa
import numpy as np
from astropy.time import Time
from cr3bp_reference import ref_rho, ref_rhs, ref_units
from oem import OrbitEphemerisMessage
from scipy.integrate import solve_ivp
from two_body_reference import independent_rhs

from orbit_opt.views import export
from orbit_opt.views.export.dynamics import mee_default_problem

DAY_S = 86400.0
MJD2000_JD = 2451544.5


# ---------------------------------------------------------------- independent references

def _dense_bang_bang(f, g, y0, t0, t1, rtol, atol, max_step):
    """[(ta, tb, u, sol)] of a bang-bang propagation: u = 1 where g(y) < 0, each arc ending
    where g crosses zero the way that ends it (DOP853 events, dense output)."""
    out, t, y = [], t0, np.asarray(y0, float)
    u = 1.0 if g(y) < 0 else 0.0
    while t < t1:
        def ev(tt, yy, *a):
            return g(yy)
        ev.terminal = True
        ev.direction = 1.0 if u == 1.0 else -1.0
        s = solve_ivp(f, (t, t1), y, method="DOP853", args=(u,), events=ev, rtol=rtol,
                      atol=atol, max_step=max_step, dense_output=True)
        assert s.status >= 0, s.message
        tb = float(s.t_events[0][0]) if s.status == 1 else float(s.t[-1])
        out.append((t, tb, u, s.sol))
        if s.status != 1:
            break
        t, y, u = tb, s.y_events[0][0], 1.0 - u
    return out


def _at(pieces, t):
    """States (n, k) of a dense bang-bang propagation at times t (clipped to its span)."""
    t = np.clip(np.atleast_1d(np.asarray(t, float)), pieces[0][0], pieces[-1][1])
    ends = np.array([p[1] for p in pieces])
    k = np.minimum(np.searchsorted(ends, t), len(pieces) - 1)
    out = np.empty((len(t), pieces[0][3](t[0]).shape[0]))
    for j in np.unique(k):
        out[k == j] = pieces[j][3](t[k == j]).T
    return out


class Reference:
    """An independent propagation of a record as legs over [t0_s, t1_s] (s from departure):
    state(leg, t_s) -> r, v [km, km/s] and the thrust direction, in the export frame."""

    def __init__(self, legs):
        self.legs = legs        # [(t0_s, t1_s, fn(t_s) -> (r, v, unit thrust direction))]

    def leg_of(self, t_mid):
        return next(k for k, (a, b, _) in enumerate(self.legs) if a <= t_mid <= b)

    def state(self, k, t_s):
        return self.legs[k][2](np.asarray(t_s, float))


# paper 000: the extremal in Cartesian coordinates (canonical units, mu = 1). The MEE costates
# map to Cartesian ones by lambda_x = (d mee / d x)^T lambda_mee (H is the same number), the
# Jacobian from complex steps of the Walker et al. conversion typed here.

def _mee_to_rv(m):
    p, f, g, h, k, L = m
    cL, sL = np.cos(L), np.sin(L)
    w, s2, a2 = 1 + f * cL + g * sL, 1 + h * h + k * k, h * h - k * k
    r, sq = p / w, np.sqrt(1.0 / p)
    return np.array([r / s2 * (cL + a2 * cL + 2 * h * k * sL),
                     r / s2 * (sL - a2 * sL + 2 * h * k * cL),
                     2 * r / s2 * (h * sL - k * cL),
                     -sq / s2 * (sL + a2 * sL - 2 * h * k * cL + g - 2 * f * h * k + a2 * g),
                     -sq / s2 * (-cL + a2 * cL + 2 * h * k * sL - f + 2 * g * h * k + a2 * f),
                     2 * sq / s2 * (h * cL + k * sL + f * h + g * k)])


def _mee_reference(rec, problem):
    du = problem.du_km
    tu = math.sqrt(du ** 3 / problem.mu_km3_s2)
    sc = problem.spacecraft
    u_max = sc.max_thrust_n / sc.initial_mass_kg / 1000.0 * tu ** 2 / du
    c = sc.exhaust_velocity_m_s / 1000.0 * tu / du
    o, chi = problem.initial_orbit, rec["parameters"]
    ti = math.tan(math.radians(o.i_deg) / 2)
    om, lp = math.radians(o.raan_deg), math.radians(o.raan_deg + o.argp_deg)
    p0 = o.a_km / du * (1 - o.e ** 2)
    mee = np.array([p0, o.e * math.cos(lp), o.e * math.sin(lp), ti * math.cos(om),
                    ti * math.sin(om), chi["x6_0_rad"]])
    jac = np.array([np.imag(_mee_to_rv(mee + 1e-30j * np.eye(6)[i])) / 1e-30 for i in range(6)]).T
    lam_mee = np.array([chi[f"lambda{i}_0"] for i in (1, 2, 3, 4, 5)] + [0.0])
    lam_x = np.linalg.solve(jac.T, lam_mee)            # (J^-1)^T lambda_mee
    y0 = np.concatenate([_mee_to_rv(mee), [1.0], lam_x, [chi["lambda7_0"]]])

    def f(t, y, u):
        r, v, x7, lr, lv = y[0:3], y[3:6], y[6], y[7:10], y[10:13]
        rn, lvn = np.linalg.norm(r), np.linalg.norm(lv)
        acc = -r / rn ** 3 - (u_max * u / x7) * lv / lvn
        dlr = lv / rn ** 3 - 3 * (r @ lv) * r / rn ** 5
        return np.concatenate([v, acc, [-u_max * u / c], dlr, -lr, [-u_max * u * lvn / x7 ** 2]])

    def minus_s(y):               # powered where S = |lambda_v| / x7 + lambda7 / c > 0
        return -(np.linalg.norm(y[10:13]) / y[6] + y[13] / c)

    pieces = _dense_bang_bang(f, minus_s, y0, 0.0, rec["tf_s"] / tu, 1e-13, 1e-14, 0.05)

    def fn(t_s):
        y = _at(pieces, t_s / tu)
        return y[:, 0:3] * du, y[:, 3:6] * du / tu, -y[:, 10:13]
    return Reference([(0.0, rec["tf_s"], fn)])


def _two_body_reference(rec, frame="icrf"):
    sc = rec["spacecraft"]
    f, rho = independent_rhs(rec["mu_sun_km3_s2"], sc["thrust_n"] / 1000.0,
                             sc["isp_s"] * sc["g0_m_s2"] / 1000.0)
    atol = np.array([1e-5] * 3 + [1e-11] * 3 + [1e-10] + [1e-19] * 3 + [1e-13] * 3 + [1e-15])
    t_dep = rec["legs"][0]["t0_mjd2000"]
    bias = erfa.bp00(2451545.0, 0.0)[0] if frame == "eme2000" else np.eye(3)
    legs = []
    for leg in rec["legs"]:
        off = (leg["t0_mjd2000"] - t_dep) * DAY_S
        tof = (leg["t1_mjd2000"] - leg["t0_mjd2000"]) * DAY_S
        pieces = _dense_bang_bang(f, rho, leg["x0"] + leg["lambda0"], 0.0, tof, 1e-12, atol,
                                  2 * DAY_S)

        def fn(t_s, pieces=pieces, off=off):
            y = _at(pieces, t_s - off)
            return y[:, 0:3] @ bias.T, y[:, 3:6] @ bias.T, -y[:, 10:13] @ bias.T
        legs.append((off, off + tof, fn))
    return Reference(legs)


def _rot_z(theta, x):
    c, s = np.cos(theta), np.sin(theta)
    return np.column_stack([c * x[:, 0] - s * x[:, 1], s * x[:, 0] + c * x[:, 1], x[:, 2]])


def _cr3bp_reference(rec, synodic=False):
    """Spiral (thrust along the synodic velocity) and shooting segments by DOP853 on the
    equations of cr3bp_reference; inertial: Earth-centred, synodic axes at departure."""
    mu, L, TU = rec["mu"], rec["length_unit_km"], rec["time_unit_s"]
    T, c = ref_units(rec)
    t_dep = -rec["spiral"]["duration"] if rec.get("spiral") else 0.0

    def to_frame(t_tu, r, v, d):
        if synodic:
            return r * L, v * L / TU, d
        th = t_tu - t_dep
        rho = r - np.array([-mu, 0.0, 0.0])
        w = v + np.column_stack([-rho[:, 1], rho[:, 0], np.zeros(len(rho))])
        return _rot_z(th, rho) * L, _rot_z(th, w) * L / TU, _rot_z(th, d)

    legs = []
    if rec.get("spiral"):
        sp = rec["spiral"]

        def fs(t, s):              # eq. 42; the gravity alone (ref_gravity also forms G)
            x, y, z, vx, vy, vz, m = s
            r1 = ((x + mu) ** 2 + y * y + z * z) ** 1.5
            r2 = ((x - 1 + mu) ** 2 + y * y + z * z) ** 1.5
            k = T / (m * math.sqrt(vx * vx + vy * vy + vz * vz))
            return [vx, vy, vz,
                    x + 2 * vy - (1 - mu) * (x + mu) / r1 - mu * (x - 1 + mu) / r2 + k * vx,
                    y - 2 * vx - (1 - mu) * y / r1 - mu * y / r2 + k * vy,
                    -(1 - mu) * z / r1 - mu * z / r2 + k * vz, -T / c]
        sol = solve_ivp(fs, (0.0, sp["duration"]), sp["state0"] + [sp["m0_kg"]],
                        method="DOP853", rtol=1e-13, atol=1e-14, dense_output=True).sol

        def fn_s(t_s):
            tau = np.clip(t_s / TU, 0.0, sp["duration"])
            y = sol(tau).T
            return to_frame(tau + t_dep, y[:, 0:3], y[:, 3:6], y[:, 3:6])
        legs.append((0.0, sp["duration"] * TU, fn_s))
    for leg in rec["legs"]:
        def f(t, y, u):
            return ref_rhs(t, y, mu, T, c, u)
        pieces = _dense_bang_bang(f, lambda y: ref_rho(y, c), leg["x0"] + leg["lambda0"],
                                  leg["t0"], leg["t1"], 1e-12, 1e-13, 1e-2)

        def fn(t_s, pieces=pieces):
            t_tu = t_s / TU + t_dep
            y = _at(pieces, t_tu)
            return to_frame(t_tu, y[:, 0:3], y[:, 3:6], -y[:, 10:13])
        legs.append(((leg["t0"] - t_dep) * TU, (leg["t1"] - t_dep) * TU, fn))
    return Reference(legs)


def reference(rec, frame=None, problem=None):
    """The independent re-propagation of a record, in the export's frame; paper 000 needs its
    problem (default: the built-in problem the record names)."""
    dyn = export.dynamics_of(rec)
    if dyn == "mee":
        return _mee_reference(rec, problem or mee_default_problem(rec["problem"]))
    if dyn == "cr3bp":
        return _cr3bp_reference(rec, synodic=frame == "synodic")
    return _two_body_reference(rec, frame or "icrf")


# ------------------------------------------------------------------------------ readers

def read_oem(path):
    """(OrbitEphemerisMessage, [(metadata, epochs Time, r (n,3) km, v (n,3) km/s)])."""
    o = OrbitEphemerisMessage.open(str(path))
    segs = []
    for s in o:
        st = list(s.states)
        segs.append((s.metadata, Time([x.epoch for x in st]), np.array([x.position for x in st]),
                     np.array([x.velocity for x in st])))
    return o, segs


