"""Ballistic CR3BP in the synodic frame (paper 001 section 5.1, eqs. 31-35).

Nondimensional units of `constants.SystemConstants`; state s = [x, y, z, v_x, v_y, v_z],
mass parameter mu in hy.par[0] so one compiled integrator serves every system.

    r' = v,    v' = g1(r) + g2(v)
    g1 = [x - (1-mu)(x+mu)/r1^3 - mu(x-1+mu)/r2^3,  y - (1-mu)y/r1^3 - mu y/r2^3,
          -(1-mu)z/r1^3 - mu z/r2^3]                                         (31)
    r1 = |r - (-mu, 0, 0)|,  r2 = |r - (1-mu, 0, 0)|                         (32, 33)
    g2 = [2 v_y, -2 v_x, 0]                                                  (34)

Jacobi constant C = 2 Omega - |v|^2 with Omega = (x^2 + y^2)/2 + (1-mu)/r1 + mu/r2; it is
the one integral of the ballistic motion (conserved to round-off by the Taylor integrator).

The state transition matrix Phi = d s(t) / d s(0) (6x6) comes from heyoka's first-order
variational equations (hy.var_ode_sys): the 36 extra states are Phi row by row.

Compiled objects are built once per process (lru_cache) and cached on disk across processes
(propagation.cache). They are templates: copy them (copy.copy) before use, as the
helpers below do.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import lru_cache

import heyoka as hy
import numpy as np

from orbit_opt.propagation.cache import enable_disk_cache

STATE_NAMES = ["x", "y", "z", "vx", "vy", "vz"]
PAR_MU = 0
# Event order in the crossing integrator: outcome -(index + 1) when one stops the run.
EV_Y_DOWN, EV_Y_UP = range(2)
_N_EVENTS = 2
_STM_SLICE = slice(6, 42)
# A ballistic arc over a few TU takes O(100) Taylor steps; a budget stops a run that has
# wandered into a near-collision instead of letting it crawl.
MAX_STEPS = 20000


def event_index(outcome):
    """Index of the terminal event that stopped a propagation, or None (heyoka reports an
    event as outcome -(index + 1); time/step limits and failures are other enum values)."""
    i = -int(outcome) - 1
    return i if 0 <= i < _N_EVENTS else None


@dataclass(frozen=True)
class BallisticSystem:
    s: list          # state variables x..vz
    rhs: list        # s' expressions, same order
    jacobi: object   # Jacobi constant C(s)


def _g1_and_radii(x, y, z, mu):
    r1 = hy.sqrt((x + mu) ** 2 + y ** 2 + z ** 2)
    r2 = hy.sqrt((x + mu - 1.0) ** 2 + y ** 2 + z ** 2)
    k1, k2 = (1.0 - mu) / r1 ** 3, mu / r2 ** 3
    g1 = [x - k1 * (x + mu) - k2 * (x - 1.0 + mu),
          y - k1 * y - k2 * y,
          -k1 * z - k2 * z]
    return g1, r1, r2


@lru_cache(maxsize=None)
def system() -> BallisticSystem:
    s = list(hy.make_vars(*STATE_NAMES))
    x, y, z, vx, vy, vz = s
    mu = hy.par[PAR_MU]
    g1, r1, r2 = _g1_and_radii(x, y, z, mu)
    g2 = [2.0 * vy, -2.0 * vx, 0.0 * vx]
    rhs = [vx, vy, vz] + [a + b for a, b in zip(g1, g2)]
    omega = 0.5 * (x ** 2 + y ** 2) + (1.0 - mu) / r1 + mu / r2
    jac = 2.0 * omega - (vx ** 2 + vy ** 2 + vz ** 2)
    return BallisticSystem(s, rhs, jac)


def _sys_pairs():
    b = system()
    return list(zip(b.s, b.rhs))


@lru_cache(maxsize=None)
def integrator_template():
    """6-state ballistic integrator, tol = machine epsilon; copy before use."""
    enable_disk_cache()
    return hy.taylor_adaptive(_sys_pairs(), [0.5, 0.0, 0.0, 0.0, 0.5, 0.0], pars=[0.01])


@lru_cache(maxsize=None)
def stm_integrator_template():
    """42-state integrator (state + STM row-major), with two terminal events on y = 0:
    EV_Y_DOWN (y decreasing) and EV_Y_UP (y increasing). Copy before use."""
    enable_disk_cache()
    vsys = hy.var_ode_sys(_sys_pairs(), hy.var_args.vars, order=1)
    y = system().s[1]
    events = [hy.t_event(y, direction=hy.event_direction.negative),
              hy.t_event(y, direction=hy.event_direction.positive)]
    # compact mode: the first (cold-cache) build takes ~1 s instead of 11-37 s, for a
    # propagation ~2x slower (1.4 ms vs 0.6 ms per L1 halo period) -- halos are cached anyway
    return hy.taylor_adaptive(vsys, [0.5, 0.0, 0.0, 0.0, 0.5, 0.0], pars=[0.01],
                              t_events=events, compact_mode=True)


@lru_cache(maxsize=None)
def _cfuncs():
    enable_disk_cache()
    b = system()
    return hy.cfunc(b.rhs, b.s), hy.cfunc([b.jacobi], b.s)


def _eval(cf, state, mu: float) -> np.ndarray:
    s = np.ascontiguousarray(state, dtype=float)
    # batch evaluation wants one parameter column per state column
    pars = np.array([mu], float) if s.ndim == 1 else np.full((1, s.shape[1]), float(mu))
    return cf(s, pars=pars)


def rhs(state, mu: float) -> np.ndarray:
    """s' at one state (6,) or at many (6, n)."""
    return _eval(_cfuncs()[0], state, mu)


def jacobi(state, mu: float):
    """Jacobi constant C = 2 Omega - v^2 at one state (6,) (float) or many (6, n)."""
    out = _eval(_cfuncs()[1], state, mu)
    return float(out[0]) if out.ndim == 1 else out[0]


def new_integrator(mu: float):
    """A private copy of the 6-state integrator with mu set."""
    ta = copy.copy(integrator_template())
    ta.pars[PAR_MU] = mu
    return ta


def new_stm_integrator(mu: float):
    """A private copy of the state + STM integrator (with the y = 0 events) with mu set."""
    ta = copy.copy(stm_integrator_template())
    ta.pars[PAR_MU] = mu
    return ta


def reset_stm(ta, state0, t0: float = 0.0) -> None:
    """Put `state0` with Phi = I into a state + STM integrator at time t0."""
    ta.time = t0
    ta.state[:6] = np.asarray(state0, float)
    ta.state[_STM_SLICE] = np.eye(6).ravel()
    ta.reset_cooldowns()


def stm_of(ta) -> np.ndarray:
    """The 6x6 STM currently in a state + STM integrator (Phi[i, j] = d s_i / d s0_j)."""
    return np.array(ta.state[_STM_SLICE]).reshape(6, 6)


def propagate(state0, t: float, mu: float, max_steps: int = MAX_STEPS) -> np.ndarray:
    """Ballistic state after time t (either sign) from state0."""
    ta = new_integrator(mu)
    ta.state[:] = np.asarray(state0, float)
    ta.time = 0.0
    oc = ta.propagate_until(float(t), max_steps=max_steps)[0]
    if oc != hy.taylor_outcome.time_limit:
        raise RuntimeError(f"ballistic propagation stopped early: {oc}")
    return np.array(ta.state)


def propagate_stm(state0, t: float, mu: float, max_steps: int = MAX_STEPS):
    """(state, Phi) after time t from state0; the y = 0 events are ignored here."""
    ta = new_stm_integrator(mu)
    reset_stm(ta, state0)
    while True:
        oc = ta.propagate_until(float(t), max_steps=max_steps)[0]
        if oc == hy.taylor_outcome.time_limit:
            break
        if event_index(oc) is None:    # step limit or a non-finite state
            raise RuntimeError(f"ballistic STM propagation stopped early: {oc}")
    return np.array(ta.state[:6]), stm_of(ta)
