"""Shared by the two-body tests: paper 001's two-body indirect system typed out by hand
(scipy integrates it; nothing of orbit_opt's numerics), for re-propagating stored records."""
import numpy as np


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
