"""Compiled heyoka objects for the Cartesian indirect system, one per (gravity, law, tol).

Built lazily, cached in-process with lru_cache and across processes by heyoka's disk cache
(propagation.cache). Integrators are templates: copy.copy one per user/thread.
Shooting Jacobians are finite differences of these (non-variational) integrators: a 14-variable
propagation takes ~2 ms, so 11 of them cost less than one propagation of the 154-equation
variational system (~40 ms in compact mode, ~100 s to compile otherwise), and the bang-bang
switch-time sensitivities come out of the differences for free.
"""
from __future__ import annotations

from functools import lru_cache

import heyoka as hy
import numpy as np

from orbit_opt.dynamics import cartesian
from orbit_opt.propagation.cache import enable_disk_cache

N_VAR = 14
EV_RHO_UP, EV_RHO_DOWN = 0, 1   # bang-bang event order (outcome -(index + 1))


def n_pars(exprs) -> int:
    """Number of runtime parameters heyoka expects for exprs (highest par index + 1)."""
    idx = [int(str(p)[1:]) for p in hy.get_params(list(exprs))]
    return max(idx) + 1 if idx else 0


@lru_cache(maxsize=None)
def integrator(gravity: str, law: str, tol: float):
    """Template taylor_adaptive for (gravity, law, tol); bang-bang has rho events."""
    enable_disk_cache()
    s = cartesian.system(gravity, law)
    events = []
    if law == "bang_bang":
        # rho upward through 0 -> coast (u = 0 for rho > 0); downward -> full thrust (eq. 12)
        events = [hy.t_event(s.switching_function, direction=hy.event_direction.positive),
                  hy.t_event(s.switching_function, direction=hy.event_direction.negative)]
    npar = n_pars(list(s.rhs) + [s.switching_function] * bool(events))
    return hy.taylor_adaptive(list(zip(s.variables, s.rhs)), [1.0] * N_VAR,
                              pars=[1.0] * npar, tol=tol, t_events=events)


class _CFunc:
    """A cfunc that takes the full parameter vector (it keeps the ones it uses)."""

    def __init__(self, exprs, variables):
        self.n = n_pars(exprs)
        self.f = hy.cfunc(list(exprs), variables)

    def __call__(self, y, pars):
        return self.f(np.asarray(y, float), pars=np.asarray(pars, float)[:self.n])


@lru_cache(maxsize=None)
def diagnostics(gravity: str, law: str) -> _CFunc:
    """[H, rho, u] over the 14 variables (for bang-bang, u = par[PAR_THROTTLE])."""
    enable_disk_cache()
    s = cartesian.system(gravity, law)
    return _CFunc([s.hamiltonian, s.switching_function, s.throttle], s.variables)


@lru_cache(maxsize=None)
def rhs(gravity: str, law: str) -> _CFunc:
    """The 14 right-hand sides (cross checks, finite differences of H)."""
    enable_disk_cache()
    s = cartesian.system(gravity, law)
    return _CFunc(s.rhs, s.variables)
