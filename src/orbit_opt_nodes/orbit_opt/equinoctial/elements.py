"""Classical <-> modified equinoctial (MEE) <-> Cartesian conversions (canonical units).

MEE as in Walker, Ireland & Owens (1985) and paper 000 eqs. (1)-(2):
p = a(1-e^2), f = e cos(W+w), g = e sin(W+w), h = tan(i/2) cos W, k = tan(i/2) sin W,
L = W + w + nu. Prograde orbits only (i < 180 deg), as the paper assumes.
"""
from __future__ import annotations

import math

import numpy as np


def classical_to_mee(a, e, i_rad, raan_rad, argp_rad, nu_rad):
    """Classical elements (a in DU, angles in rad) -> [p, f, g, h, k, L]."""
    p = a * (1.0 - e * e)
    lon_peri = raan_rad + argp_rad
    t = math.tan(i_rad / 2.0)
    return np.array([p, e * math.cos(lon_peri), e * math.sin(lon_peri),
                     t * math.cos(raan_rad), t * math.sin(raan_rad),
                     lon_peri + nu_rad])


def mee_to_classical(mee):
    """[p, f, g, h, k, L] -> (a, e, i, raan, argp, nu); angles in rad, a in DU."""
    p, f, g, h, k, L = (float(v) for v in mee[:6])
    e = math.hypot(f, g)
    a = p / (1.0 - e * e)
    i = 2.0 * math.atan(math.hypot(h, k))
    raan = math.atan2(k, h)
    lon_peri = math.atan2(g, f)
    return a, e, i, raan, lon_peri - raan, L - lon_peri


def mee_to_cartesian(mee, mu=1.0):
    """[p, f, g, h, k, L] -> (r, v) inertial, arrays of 3 (Walker et al. 1985)."""
    p, f, g, h, k, L = (float(v) for v in mee[:6])
    cL, sL = math.cos(L), math.sin(L)
    w = 1.0 + f * cL + g * sL
    r = p / w
    alpha2 = h * h - k * k
    s2 = 1.0 + h * h + k * k
    sq = math.sqrt(mu / p)
    pos = np.array([
        r / s2 * (cL + alpha2 * cL + 2 * h * k * sL),
        r / s2 * (sL - alpha2 * sL + 2 * h * k * cL),
        2 * r / s2 * (h * sL - k * cL),
    ])
    vel = np.array([
        -sq / s2 * (sL + alpha2 * sL - 2 * h * k * cL + g - 2 * f * h * k + alpha2 * g),
        -sq / s2 * (-cL + alpha2 * cL + 2 * h * k * sL - f + 2 * g * h * k + alpha2 * f),
        2 * sq / s2 * (h * cL + k * sL + f * h + g * k),
    ])
    return pos, vel


def cartesian_to_mee(r, v, mu=1.0):
    """Inertial (r, v) -> [p, f, g, h, k, L] with L unwrapped to (-pi, pi]."""
    r = np.asarray(r, float)
    v = np.asarray(v, float)
    rn = np.linalg.norm(r)
    hvec = np.cross(r, v)
    hn = np.linalg.norm(hvec)
    p = hn * hn / mu
    hh = hvec / hn
    k_ = hh[0] / (1.0 + hh[2])
    h_ = -hh[1] / (1.0 + hh[2])
    # equinoctial frame
    s2 = 1.0 + h_ * h_ + k_ * k_
    fhat = np.array([1.0 - k_ * k_ + h_ * h_, 2 * k_ * h_, -2 * k_]) / s2
    ghat = np.array([2 * k_ * h_, 1.0 + k_ * k_ - h_ * h_, 2 * h_]) / s2
    evec = np.cross(v, hvec) / mu - r / rn
    f = float(evec @ fhat)
    g = float(evec @ ghat)
    L = math.atan2(float(r @ ghat), float(r @ fhat))
    return np.array([p, f, g, h_, k_, L])


def lvlh_frame(r, v):
    """Rows: r_hat, theta_hat, h_hat (the paper's LVLH axes)."""
    r = np.asarray(r, float)
    v = np.asarray(v, float)
    rh = r / np.linalg.norm(r)
    hv = np.cross(r, v)
    hh = hv / np.linalg.norm(hv)
    th = np.cross(hh, rh)
    return np.vstack([rh, th, hh])
