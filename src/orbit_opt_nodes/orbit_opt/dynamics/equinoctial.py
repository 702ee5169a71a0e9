"""Paper 000's indirect system: MEE state x1..x7 and costates lambda1..lambda7.

The Gauss equations are the standard Walker/Battin form (the OCR of paper 000's eq. 5 is
garbled). The control is eliminated with Pontryagin's principle in vector form:
thrust direction d = -B^T lambda_y / |B^T lambda_y| (LVLH r, theta, h), so
H = H0 - u S with switching function S = |B^T lambda_y| / x7 + lambda7 / c (eq. 24).
Costate equations lambda' = -dH/dx come from heyoka's symbolic differentiation.

Canonical units (mu = 1). Runtime parameters: par[0] = u_max [DU/TU^2] (T_max/m0),
par[1] = c [DU/TU], par[2] = throttle in {0, 1}. So one compiled integrator serves every
thrust level and problem.
"""
from __future__ import annotations

from dataclasses import dataclass

import heyoka as hy

STATE_NAMES = ["x1", "x2", "x3", "x4", "x5", "x6", "x7"]
COSTATE_NAMES = ["l1", "l2", "l3", "l4", "l5", "l6", "l7"]
PAR_U_MAX, PAR_C, PAR_THROTTLE = 0, 1, 2


@dataclass(frozen=True)
class MEEIndirectSystem:
    """Expressions of the 14-equation system and its diagnostics."""
    x: list            # state variables x1..x7
    lam: list          # costate variables l1..l7
    rhs: list          # [x', lambda'] expressions, same order as x + lam
    hamiltonian: object
    switching_function: object
    b_t_lambda: list   # B^T lambda_y: LVLH components (r, theta, h)
    h0: object         # Keplerian part of H (lambda6 * L')


def gauss_matrix(x):
    """B (6x3, rows x1..x6, columns LVLH r, theta, h) and the Keplerian drift, mu = 1."""
    p, f, g, h, k, L = x[:6]
    cL, sL = hy.cos(L), hy.sin(L)
    w = 1.0 + f * cL + g * sL
    sq = hy.sqrt(p)          # sqrt(p / mu)
    s2 = 1.0 + h * h + k * k
    hk = h * sL - k * cL
    B = [
        [0.0 * p, 2.0 * p / w * sq, 0.0 * p],
        [sq * sL, sq * ((w + 1.0) * cL + f) / w, -sq * g * hk / w],
        [-sq * cL, sq * ((w + 1.0) * sL + g) / w, sq * f * hk / w],
        [0.0 * p, 0.0 * p, sq * s2 * cL / (2.0 * w)],
        [0.0 * p, 0.0 * p, sq * s2 * sL / (2.0 * w)],
        [0.0 * p, 0.0 * p, sq * hk / w],
    ]
    drift = [0.0 * p] * 5 + [w * w / (p * sq)]    # L' = sqrt(mu p) (w/p)^2
    return B, drift


def build_system() -> MEEIndirectSystem:
    x = list(hy.make_vars(*STATE_NAMES))
    lam = list(hy.make_vars(*COSTATE_NAMES))
    u_max, c, throttle = hy.par[PAR_U_MAX], hy.par[PAR_C], hy.par[PAR_THROTTLE]
    B, drift = gauss_matrix(x)
    btl = [sum(B[i][j] * lam[i] for i in range(6)) for j in range(3)]
    norm_btl = hy.sqrt(btl[0] ** 2 + btl[1] ** 2 + btl[2] ** 2)
    x7 = x[6]
    u = u_max * throttle
    # optimal direction d = -btl/|btl|; acceleration (u/x7) d
    acc = [-(u / x7) * b / norm_btl for b in btl]
    xdot = [drift[i] + sum(B[i][j] * acc[j] for j in range(3)) for i in range(6)]
    xdot.append(-u / c)
    h0 = lam[5] * drift[5]
    S = norm_btl / x7 + lam[6] / c
    # Same function as sum(lam_i x_i'), because lam^T B d = -|B^T lam| for the optimal d; this
    # form differentiates into a ~40 % smaller graph (heyoka decomposition 431 vs 747), so faster steps.
    H = h0 - u * S
    lamdot = [-hy.diff(H, xi) for xi in x]
    return MEEIndirectSystem(x=x, lam=lam, rhs=xdot + lamdot, hamiltonian=H,
                             switching_function=S, b_t_lambda=btl, h0=h0)


_SYSTEM: MEEIndirectSystem | None = None


def system() -> MEEIndirectSystem:
    """The expressions, built once per process."""
    global _SYSTEM
    if _SYSTEM is None:
        _SYSTEM = build_system()
    return _SYSTEM
