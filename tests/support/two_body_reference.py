"""Shared by the two-body tests: paper 001's two-body indirect system typed out by hand
(scipy integrates it; nothing of orbit_opt's numerics), for re-propagating stored records."""
import numpy as np
from scipy.integrate import solve_ivp

DAY_S = 86400.0


def independent_rhs(mu, T_kN, c_km_s):
    """Hand-written eqs. (1), (2), (12)-(14) in km, km/s, kg, s (not the heyoka system)."""
    def rho(y):
        return 1.0 - c_km_s * np.linalg.norm(y[10:13]) / y[6] - y[13]

    def f(t, y, u):
        r, v, m, lr, lv = y[0:3], y[3:6], y[6], y[7:10], y[10:13]
        rn, lvn = np.linalg.norm(r), np.linalg.norm(lv)
        g = -mu * r / rn ** 3
        acc = -(T_kN * u / m) * lv / lvn
        dlr = mu / rn ** 3 * lv - 3 * mu * (r @ lv) / rn ** 5 * r
        return np.concatenate([v, g + acc, [-T_kN * u / c_km_s], dlr, -lr,
                               [-T_kN * u * lvn / m ** 2]])
    return f, rho


def propagate_leg(rec, leg, max_step_days: float):
    """A stored leg re-propagated by independent_rhs under scipy's DOP853, switching the
    throttle at each sign change of rho: (final 14-state, switch times [s from the leg's t0])."""
    sc = rec["spacecraft"]
    T_kN, c = sc["thrust_n"] / 1000.0, sc["isp_s"] * sc["g0_m_s2"] / 1000.0
    f, rho = independent_rhs(rec["mu_sun_km3_s2"], T_kN, c)
    y = np.array(leg["x0"] + leg["lambda0"], float)
    t, tf = 0.0, (leg["t1_mjd2000"] - leg["t0_mjd2000"]) * DAY_S
    u = 1.0 if rho(y) < 0 else 0.0
    atol = np.array([1e-5] * 3 + [1e-11] * 3 + [1e-10] + [1e-19] * 3 + [1e-13] * 3 + [1e-15])
    switches = []
    while t < tf:
        ev = lambda tt, yy, uu=u: rho(yy)     # noqa: E731
        ev.terminal = True
        ev.direction = 1.0 if u == 1.0 else -1.0
        s = solve_ivp(f, (t, tf), y, method="DOP853", args=(u,), events=ev, rtol=1e-12,
                      atol=atol, max_step=max_step_days * DAY_S)
        t, y = s.t[-1], s.y[:, -1]
        if s.status == 1:
            switches.append(t)
            u = 1.0 - u
            t = t + 1e-6            # step off the switching surface
            y = y + f(t, y, u) * 1e-6
    return y, switches
