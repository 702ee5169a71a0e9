"""Adjoint control transformation (paper 001 eq. 43; Ranieri & Ocampo 2005).

The ACT replaces the six position/velocity costates at t0 by quantities with a physical
meaning in the spacecraft's velocity frame:

    (lambda_r0, lambda_v0) = T(beta, beta_dot, gamma, gamma_dot, Lambda, Lambda_dot)

beta, gamma   in-plane and out-of-plane angles of the thrust direction
              alpha = -lambda_v / |lambda_v| (eq. 12) in the velocity frame,
              alpha = cos(gamma) cos(beta) i_v + cos(gamma) sin(beta) i_n + sin(gamma) i_h
beta_dot, gamma_dot   their time derivatives at t0
Lambda        |lambda_v(t0)| (the primer magnitude), Lambda_dot its time derivative.

Velocity frame (defined here; the paper does not print it): i_v = v / |v|,
i_h = (r - o) x v / |(r - o) x v| (normal to the osculating plane about the origin o, the
barycentre by default, the Earth for geocentric departures), i_n = i_h x i_v. The angle
rates are taken relative to this frame as it turns along the BALLISTIC flow
(r' = v, v' = g1 + g2): that keeps T independent of the throttle law and of lambda_m (an
exact, invertible change of variables either way; only the meaning of beta_dot, gamma_dot on
a thrust arc differs by the thrust-induced frame rate).

Costate equations used (eqs. 39-40, synodic frame): lambda_v' = -lambda_r - G2^T lambda_v,
G2^T lambda_v = (-2 lambda_vy, 2 lambda_vx, 0), so lambda_r = -lambda_v' - G2^T lambda_v.
With lambda_v = -Lambda alpha:
    lambda_v' = -Lambda_dot alpha - Lambda (R' a + R (a_beta beta_dot + a_gamma gamma_dot))
where R = [i_v, i_n, i_h] and a = a(beta, gamma) the unit vector in frame components.

Units: nondimensional CR3BP (L, TU) with the mass unit m0 (so Table 10's bounds,
Lambda in [0, 0.1], apply); multiply lambda_r, lambda_v by m0 [kg] for costates with J in kg.
"""
from __future__ import annotations

import numpy as np

from orbit_opt.cr3bp import ballistic


def _g2t(lv):
    return np.array([-2.0 * lv[1], 2.0 * lv[0], 0.0])


def velocity_frame(state, mu: float, origin=(0.0, 0.0, 0.0)):
    """(R, R_dot): R = [i_v, i_n, i_h] as columns, R_dot its derivative along the ballistic
    flow at `state` (6, synodic, nondimensional)."""
    s = np.asarray(state, float)[:6]      # a trailing mass is ignored
    r = s[0:3] - np.asarray(origin, float)
    v = s[3:6]
    acc = ballistic.rhs(s, mu)[3:6]
    vn = np.linalg.norm(v)
    h = np.cross(r, v)
    hn = np.linalg.norm(h)
    if vn == 0.0 or hn == 0.0:
        raise ValueError("ACT velocity frame undefined: zero velocity or r parallel to v")
    iv = v / vn
    ih = h / hn
    i_n = np.cross(ih, iv)
    iv_d = (acc - np.dot(acc, iv) * iv) / vn
    h_d = np.cross(r, acc)
    ih_d = (h_d - np.dot(h_d, ih) * ih) / hn
    in_d = np.cross(ih_d, iv) + np.cross(ih, iv_d)
    return np.column_stack([iv, i_n, ih]), np.column_stack([iv_d, in_d, ih_d])


def _unit(beta, gamma):
    cb, sb, cg, sg = np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
    a = np.array([cg * cb, cg * sb, sg])
    a_b = np.array([-cg * sb, cg * cb, 0.0])
    a_g = np.array([-sg * cb, -sg * sb, cg])
    return a, a_b, a_g


def act_to_costates(act, state, mu: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(beta, beta_dot, gamma, gamma_dot, Lambda, Lambda_dot) -> [lambda_r; lambda_v] (6)."""
    beta, beta_d, gamma, gamma_d, lam, lam_d = (float(x) for x in act)
    if not np.all(np.isfinite([beta, beta_d, gamma, gamma_d, lam, lam_d])):
        raise ValueError(f"ACT variables must be finite, got {act!r}")
    R, Rd = velocity_frame(state, mu, origin)
    a, a_b, a_g = _unit(beta, gamma)
    alpha = R @ a
    alpha_d = Rd @ a + R @ (a_b * beta_d + a_g * gamma_d)
    lv = -lam * alpha
    lv_d = -lam_d * alpha - lam * alpha_d
    lr = -lv_d - _g2t(lv)
    return np.concatenate([lr, lv])


def costates_to_act(costates, state, mu: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Inverse of act_to_costates: [lambda_r; lambda_v] (6) -> the six ACT variables,
    beta in (-pi, pi], gamma in [-pi/2, pi/2]. Needs lambda_v != 0 and |gamma| < pi/2."""
    z = np.asarray(costates, float)
    lr, lv = z[0:3], z[3:6]
    lam = float(np.linalg.norm(lv))
    if lam == 0.0:
        raise ValueError("costates_to_act: lambda_v = 0 has no thrust direction")
    R, Rd = velocity_frame(state, mu, origin)
    alpha = -lv / lam
    a = R.T @ alpha
    gamma = float(np.arcsin(np.clip(a[2], -1.0, 1.0)))
    beta = float(np.arctan2(a[1], a[0]))
    lv_d = -lr - _g2t(lv)
    lam_d = float(-np.dot(alpha, lv_d))
    alpha_d = -(lv_d + lam_d * alpha) / lam
    w = R.T @ (alpha_d - Rd @ a)
    _, a_b, a_g = _unit(beta, gamma)
    cg2 = np.cos(gamma) ** 2
    if cg2 < 1e-300:
        raise ValueError("costates_to_act: thrust along the frame normal (gamma = +-pi/2)")
    beta_d = float(np.dot(w, a_b) / cg2)
    gamma_d = float(np.dot(w, a_g))
    return np.array([beta, beta_d, gamma, gamma_d, lam, lam_d])
