"""Compiled heyoka objects, built once per process and cached on disk across processes.

heyoka's first LLVM build of the 14-equation system takes ~20 s; its disk cache brings a
later process's build down to ~0.2 s.
"""
from __future__ import annotations

from functools import lru_cache

import heyoka as hy

from orbit_opt.dynamics import equinoctial as mee_indirect
from orbit_opt.propagation.cache import enable_disk_cache

# Event order in every integrator: these indices come back as outcome -(index + 1).
EV_SWITCH_ON, EV_SWITCH_OFF, EV_MASS_FLOOR, EV_P_FLOOR = range(4)


@lru_cache(maxsize=None)
def mee_integrator(tol: float, mass_floor: float, p_floor: float):
    """Template integrator for the MEE indirect system; copy it (copy.copy) per user."""
    enable_disk_cache()
    s = mee_indirect.system()
    events = [
        hy.t_event(s.switching_function, direction=hy.event_direction.positive),
        hy.t_event(s.switching_function, direction=hy.event_direction.negative),
        hy.t_event(s.x[6] - mass_floor, direction=hy.event_direction.negative),
        hy.t_event(s.x[0] - p_floor, direction=hy.event_direction.negative),
    ]
    return hy.taylor_adaptive(list(zip(s.x + s.lam, s.rhs)), [1.0] * 14,
                              pars=[0.0, 1.0, 0.0], tol=tol, t_events=events)


@lru_cache(maxsize=None)
def mee_diagnostics():
    """cfunc of [H, S, H0, btl_r, btl_t, btl_h] over vars x1..x7, l1..l7."""
    enable_disk_cache()
    s = mee_indirect.system()
    return hy.cfunc([s.hamiltonian, s.switching_function, s.h0] + s.b_t_lambda,
                    s.x + s.lam)


@lru_cache(maxsize=None)
def mee_rhs_cfunc():
    """cfunc of the 14 right-hand sides (for finite-difference and cross checks)."""
    enable_disk_cache()
    s = mee_indirect.system()
    return hy.cfunc(s.rhs, s.x + s.lam)


@lru_cache(maxsize=None)
def mee_integrator_scheduled(tol: float, mass_floor: float, p_floor: float):
    """Like mee_integrator, without the switching events: for a throttle schedule given in
    advance (structured shooting). Guard events keep their indices 0 (mass) and 1 (p)."""
    enable_disk_cache()
    s = mee_indirect.system()
    events = [
        hy.t_event(s.x[6] - mass_floor, direction=hy.event_direction.negative),
        hy.t_event(s.x[0] - p_floor, direction=hy.event_direction.negative),
    ]
    return hy.taylor_adaptive(list(zip(s.x + s.lam, s.rhs)), [1.0] * 14,
                              pars=[0.0, 1.0, 0.0], tol=tol, t_events=events)
