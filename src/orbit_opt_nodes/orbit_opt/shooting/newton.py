"""Newton solves of a shooting residual F(z) = 0, shared by every leg and chain shooter.

A residual here is `residual(z) -> (F, info)`: F the residual vector; info is a bool or an
object with `.ok` (a propagation), false when the propagation failed (the shooter then
returns a large F, so a line search backs off).

- `fd_jacobian`: difference Jacobian of the exact propagation (forward, or central for the
  bang-bang residual, whose kinks make forward errors large; see cr3bp/leg.py).
- `hybrid`: MINPACK's hybrj (trust-region dogleg, global) with F and J as separate callables.
  MINPACK needs J only at the start and on restarts (rank-1 updates in between); scipy's
  `root(jac=True)` would compute the n-column difference Jacobian at every F evaluation.
  The iterates are the same, the propagations ~4x fewer (measured on the CR3BP L1 -> L2
  energy rows, docs/research-log/cr3bp-halo.md).
- `damped`: Newton with a fresh Jacobian every iteration and a backtracking line search on
  |F| (fast and reliable near a solution, also across the kinks of a bang-bang residual).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import root


def ok(info) -> bool:
    """Whether a residual's info says the propagation succeeded.

    Parameters
    ----------
    info : bool or object
        A bool, or an object with `.ok` (e.g. a propagation.cartesian.Propagation).

    Returns
    -------
    bool
        info itself, or bool(info.ok).
    """
    return info if isinstance(info, bool) else bool(info.ok)


def fd_jacobian(residual, z, F0=None, step: float = 1e-7, floor: float = 1e-3,
                central: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(J, F(z)): column j by a step h = step max(|z_j|, floor); central differences use
    h / 10 on both sides (their error is second order).

    Parameters
    ----------
    residual : callable
        residual(z) -> (F, info).
    z : array (n,)
        The point, in the residual's own (internal) units.
    F0 : array (m,), optional
        F(z) if already known (saves one call); forward differences use it.
    step : float, optional
        Relative step (default 1e-7).
    floor : float, optional
        Smallest |z_j| the step is scaled by (default 1e-3).
    central : bool, optional
        Central differences (for the bang-bang residual, whose kinks make forward errors
        large).

    Returns
    -------
    J : array (m, n)
        dF/dz by differences.
    F0 : array (m,)
        F(z).
    """
    z = np.asarray(z, float)
    if F0 is None:
        F0 = residual(z)[0]
    J = np.empty((len(F0), len(z)))
    for j in range(len(z)):
        h = step * max(abs(z[j]), floor)
        zp = z.copy()
        if central:
            h = 0.1 * h
            zp[j] = z[j] + h
            zm = z.copy()
            zm[j] -= h
            J[:, j] = (residual(zp)[0] - residual(zm)[0]) / (2 * h)
        else:
            zp[j] += h
            J[:, j] = (residual(zp)[0] - F0) / h
    return J, F0


def hybrid(residual, z0, jacobian=None, max_nfev: int = 60, xtol: float = 1e-14,
           **fd) -> np.ndarray:
    """MINPACK hybrj from z0; returns its last iterate (z0 if MINPACK raised).

    jacobian(z, F0) -> J; default fd_jacobian(residual, z, F0, **fd). F at the point J is
    asked for is reused when it was the last F evaluated (MINPACK asks J at its accepted
    point, whose F it has just computed).

    Parameters
    ----------
    residual : callable
        residual(z) -> (F, info); F square (len(F) == len(z)).
    z0 : array (n,)
        The start.
    jacobian : callable, optional
        jacobian(z, F0 or None) -> J (n, n).
    max_nfev : int, optional
        MINPACK's maxfev (F evaluations; default 60).
    xtol : float, optional
        MINPACK's relative step tolerance (default 1e-14).
    **fd
        Keywords of fd_jacobian (step, floor, central) for the default Jacobian.

    Returns
    -------
    array (n,)
        MINPACK's last iterate, converged or not (the caller checks |F| itself).
    """
    last = {}

    def fun(z):
        F = residual(z)[0]
        last["z"], last["F"] = np.array(z, float), F
        return F

    def jac(z):
        F0 = last["F"] if "z" in last and np.array_equal(last["z"], z) else None
        if jacobian is not None:
            return jacobian(z, F0)
        return fd_jacobian(residual, z, F0, **fd)[0]

    try:
        return root(fun, np.asarray(z0, float), jac=jac, method="hybr",
                    options={"xtol": xtol, "maxfev": max_nfev}).x
    except (ValueError, FloatingPointError, np.linalg.LinAlgError):
        return np.asarray(z0, float)


def damped(residual, jacobian, z0, max_iter: int = 20, stop: float = 1e-12,
           backtracks: int = 8):
    """Damped Newton from z0: (z, F, info) at the last accepted iterate.

    jacobian(z, F) -> J. Each step halves its length up to `backtracks` times until |F|
    decreases (Armijo factor 1e-4); stops at |F| < stop or when no step decreases |F|.

    Parameters
    ----------
    residual : callable
        residual(z) -> (F, info).
    jacobian : callable
        jacobian(z, F) -> J (square; a singular J falls back to least squares).
    z0 : array (n,)
        The start.
    max_iter : int, optional
        Newton iterations at most (default 20).
    stop : float, optional
        |F| (2-norm) below which the iteration stops, with a successful propagation.
    backtracks : int, optional
        Step halvings per iteration before giving up (default 8).

    Returns
    -------
    z : array (n,)
        The last accepted iterate.
    F : array
        Its residual.
    info : bool or object
        Its propagation info (see ok()).
    """
    z = np.asarray(z0, float).copy()
    F, info = residual(z)
    nF = float(np.linalg.norm(F))
    for _ in range(max_iter):
        if ok(info) and nF < stop:
            break
        J = jacobian(z, F)
        try:
            dz = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            dz = np.linalg.lstsq(J, -F, rcond=None)[0]
        if not np.all(np.isfinite(dz)):
            break
        a = 1.0
        for _ in range(backtracks):
            zt = z + a * dz
            Ft, infot = residual(zt)
            nt = float(np.linalg.norm(Ft))
            if ok(infot) and nt < nF * (1.0 - 1e-4 * a):
                break
            a *= 0.5
        else:
            break
        z, F, info, nF = zt, Ft, infot, nt
    return z, F, info
