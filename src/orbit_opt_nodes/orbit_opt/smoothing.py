"""Smoothing continuation towards the bang-bang extremal (paper 001 section 3.3, eq. 30).

The throttle u = 1/(1 + exp(-S/eps)) makes the shooting function smooth, with a far larger
convergence radius than the bang-bang one; the solution for eps_k seeds eps_{k+1}, and the
last one seeds the bang-bang shooting of refine.py. Same unknowns chi and the same conditions
(psi = 0, free-element costates = 0, H_reg,f = 0, unit costate norm).
"""
from __future__ import annotations

import copy
import math

import heyoka as hy
import numpy as np
from scipy.optimize import least_squares
from scipy.special import expit, xlogy

from . import jit
from .cost import TransferEvaluator
from .dynamics.mee_indirect import PAR_C, PAR_THROTTLE, PAR_U_MAX
from .propagate import GuardSettings

BIG = 1.0e3


class SmoothedShooting:
    def __init__(self, ev: TransferEvaluator, tol: float = 1e-12,
                 guards: GuardSettings = GuardSettings()):
        self.ev = ev
        self.ta = copy.copy(jit.mee_smoothed_integrator(tol, guards.mass_floor, guards.p_floor))
        self.ta.pars[PAR_U_MAX] = ev.problem.u_max
        self.ta.pars[PAR_C] = ev.problem.c
        self.diag = jit.mee_smoothed_diagnostics()
        self.max_steps = guards.max_steps * 5
        self.lo = np.array(ev.problem.lower)
        self.span = np.array(ev.problem.upper) - self.lo

    def final_state(self, chi, eps: float):
        ta = self.ta
        ta.time = 0.0
        ta.state[:] = self.ev.initial_state(chi)
        ta.pars[PAR_THROTTLE] = eps
        oc = ta.propagate_until(self.ev.tf_canonical(chi), max_steps=self.max_steps)[0]
        ok = oc == hy.taylor_outcome.time_limit and np.all(np.isfinite(ta.state))
        return ok, np.array(ta.state)

    def residuals(self, chi, eps: float) -> np.ndarray:
        ok, y = self.final_state(chi, eps)
        n = self.ev.n_residuals + 1
        if not ok:
            return np.full(n, BIG)
        x, lam = y[:7], y[7:]
        ev = self.ev
        res = [x[i] - ev.target_mee[i] for i in range(6) if ev.constrained[i]]
        res += [lam[i] for i in range(6) if not ev.constrained[i]]
        res.append(self.hamiltonian_reg(y, eps))
        res.append(np.linalg.norm(np.asarray(chi[:6])) - 1.0)
        return np.array(res)

    def hamiltonian_reg(self, y, eps: float) -> float:
        """H + eps u_max [u ln u + (1-u) ln(1-u)] at u = sigma(S/eps), evaluated stably."""
        p = self.ev.problem
        S = self.ev.prop.switching(y)
        z = S / eps
        u = expit(z)
        H = self.ev.prop.diagnostics(y, throttle=u)[0]
        return float(H + eps * p.u_max * (xlogy(u, u) + xlogy(1.0 - u, 1.0 - u)))

    def _safe(self, chi, eps):
        r = self.residuals(chi, eps)
        return np.where(np.isfinite(r), r, BIG)

    def solve(self, chi0, eps: float, max_nfev: int = 400):
        z0 = (np.asarray(chi0, float) - self.lo) / self.span
        z0 = np.clip(z0, 0.0, 1.0)
        r = least_squares(lambda z: self._safe(self.lo + z * self.span, eps), z0,
                          bounds=(0.0, 1.0), method="trf", x_scale="jac", xtol=1e-14,
                          ftol=1e-14, gtol=1e-14, max_nfev=max_nfev)
        return self.lo + r.x * self.span, float(np.linalg.norm(r.fun)), int(r.nfev)

    def continuation(self, chi0, eps_schedule=(1.0, 0.3, 0.1, 0.03, 0.01, 3e-3, 1e-3, 3e-4, 1e-4),
                     accept: float = 1e-6, log=None):
        """Returns (chi, last eps reached with residual <= accept, history)."""
        chi = np.array(chi0, float)
        chi[:6] /= max(np.linalg.norm(chi[:6]), 1e-300)
        history = []
        reached = None
        for eps in eps_schedule:
            cand, res, nfev = self.solve(chi, eps)
            history.append((eps, res, nfev))
            if log:
                log(f"eps {eps:.1e}: residual {res:.2e} ({nfev} evals)")
            if res > accept and reached is None:
                # first level not solved: keep iterating from the best point anyway
                chi = cand
                continue
            if res > accept:
                break
            chi, reached = cand, eps
        return chi, reached, history
