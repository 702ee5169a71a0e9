"""Propagation of the Cartesian indirect system for one throttle law.

Bang-bang: every sign change of rho is a terminal event located inside the Taylor step
(heyoka's polynomial root finding), so short arcs are not missed; the integration restarts
with the throttle set from the crossing direction (downward -> u = 1, upward -> u = 0), never
by blind toggling. Smooth laws (energy, eq. 30) integrate straight through.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from orbit_opt.dynamics import cartesian
from orbit_opt.propagation import cartesian_integrators as integrators
from orbit_opt.propagation import stepping
from orbit_opt.propagation.status import Status


@dataclass
class Propagation:
    """What LegPropagator.propagate returns (internal units of the caller's leg).

    Parameters
    ----------
    status : Status
        Why it stopped (Status.OK: at tf; else STEP_BUDGET, TOO_MANY_SWITCHES, NON_FINITE or
        INVALID_INPUT).
    y : array (14,)
        [r, v, m, lambda_r, lambda_v, lambda_m] at the end.
    switch_times : list of float, optional
        Throttle switches [internal time units from t = 0] (bang-bang only).
    initial_throttle : float, optional
        The bang-bang throttle at t = 0 (0 or 1).
    t_grid : array (k,) or None, optional
        The sample times asked for.
    y_grid : array (k, 14) or None, optional
        The 14-vector at t_grid (NaN where not reached).
    u_grid : array (k,) or None, optional
        Throttle samples on t_grid.
    """
    status: Status
    y: np.ndarray                 # 14-vector at the end
    switch_times: list = field(default_factory=list)   # internal time units from t = 0
    initial_throttle: float = 0.0
    t_grid: np.ndarray | None = None
    y_grid: np.ndarray | None = None   # (len(t_grid), 14)
    u_grid: np.ndarray | None = None   # throttle samples on t_grid

    @property
    def ok(self) -> bool:
        """Whether the propagation reached tf with a finite state (status == Status.OK)."""
        return self.status == Status.OK


class LegPropagator:
    """One compiled integrator (copied from the template) for one (gravity, law, tol).

    The Cartesian indirect system of dynamics.cartesian (paper 001 eqs. 1-2, 12-14; CR3BP eqs.
    31-41) in the caller's internal units: length L, time TU, mass unit m0.

    Parameters
    ----------
    gravity : str
        "two_body" (mu / r^2 about the origin) or "cr3bp" (synodic frame).
    law : str
        Throttle law: "bang_bang" (eq. 12), "fuel_exp" or "fuel_atan" (eq. 30, with p),
        "energy" (eqs. 25-29) or "energy_mass" (energy control with the mass equation).
    tol : float
        heyoka's integration tolerance.
    mu : float
        Gravitational parameter, internal units (two-body: 1; CR3BP: the mass parameter).
    thrust : float
        T_max [m0 L/TU^2].
    c : float
        Exhaust velocity Isp g0 [L/TU].
    p : float, optional
        Smoothing parameter of the fuel laws (eq. 30).
    max_switches : int, optional
        Most bang-bang switches (Status.TOO_MANY_SWITCHES beyond).
    max_steps : int, optional
        Most Taylor steps (Status.STEP_BUDGET beyond).
    """

    def __init__(self, gravity: str, law: str, tol: float, mu: float, thrust: float,
                 c: float, p: float = 1.0, max_switches: int = 200, max_steps: int = 200000):
        self.gravity, self.law, self.tol = gravity, law, tol
        self._ta = copy.copy(integrators.integrator(gravity, law, tol))
        self._diag = integrators.diagnostics(gravity, law)
        self.pars = np.zeros(cartesian.N_PARS)
        self.pars[cartesian.PAR_MU] = mu
        self.pars[cartesian.PAR_T] = thrust
        self.pars[cartesian.PAR_C] = c
        self.pars[cartesian.PAR_P] = p
        self.max_switches = max_switches
        self.max_steps = max_steps
        self._sync_pars()

    def _sync_pars(self):
        n = len(self._ta.pars)
        self._ta.pars[:] = self.pars[:n]

    def set_p(self, p: float):
        """Set the smoothing parameter p of the fuel laws (eq. 30).

        Parameters
        ----------
        p : float
            The new p (>= 1 in the continuation).
        """
        self.pars[cartesian.PAR_P] = p
        self._sync_pars()

    def diagnostics(self, y, throttle: float | None = None):
        """(H, rho, u) at y; for bang-bang, u is the optimal throttle unless given.

        Parameters
        ----------
        y : array (14,)
            [r, v, m, lambda_r, lambda_v, lambda_m], internal units.
        throttle : float, optional
            Bang-bang only: the throttle to evaluate H with; None: 1 where rho < 0, else 0.

        Returns
        -------
        H : float
            The Hamiltonian, internal units.
        rho : float
            The switching function rho = 1 - c |lambda_v| / m - lambda_m (eq. 13).
        u : float
            The throttle of the law at y.
        """
        pars = self.pars.copy()
        if self.law == "bang_bang":
            if throttle is None:
                rho = self._diag(y, pars)[1]
                throttle = 1.0 if rho < 0 else 0.0
            pars[cartesian.PAR_THROTTLE] = throttle
        h, rho, u = self._diag(y, pars)
        return float(h), float(rho), float(u)

    def propagate(self, y0, tf: float, t_grid=None) -> Propagation:
        """Integrate y0 from t = 0 to tf (internal units); sample on t_grid if given.

        Bang-bang: the initial throttle is that of rho(y0), every sign change of rho is an event
        that sets it from the crossing direction. Smooth laws integrate straight through. An
        invalid y0 or tf gives Status.INVALID_INPUT.

        Parameters
        ----------
        y0 : array (14,)
            Initial [r, v, m, lambda_r, lambda_v, lambda_m], internal units.
        tf : float
            Final time [TU], > 0.
        t_grid : array (k,), optional
            Sample times in [0, tf] [TU].

        Returns
        -------
        Propagation
            Status, final 14-vector, switch times and the samples.
        """
        y0 = np.asarray(y0, float)
        if not (np.all(np.isfinite(y0)) and math.isfinite(tf) and tf > 0):
            return Propagation(Status.INVALID_INPUT, y0)
        ta = self._ta
        ta.time = 0.0
        ta.state[:] = y0
        if self.law != "bang_bang":
            return self._propagate_smooth(y0, tf, t_grid)
        ta.reset_cooldowns()
        rho0 = self.diagnostics(y0)[1]
        throttle = 1.0 if rho0 < 0 else 0.0
        u0 = throttle
        self.pars[cartesian.PAR_THROTTLE] = throttle
        self._sync_pars()
        switches, segments = [], []
        steps, status = 0, Status.OK
        record = t_grid is not None
        while True:
            ev, steps = stepping.next_event(ta, tf, steps, self.max_steps, record, segments,
                                            throttle)
            if ev == stepping.END:
                break
            if ev == stepping.BUDGET:
                status = Status.STEP_BUDGET
                break
            if ev in (integrators.EV_RHO_UP, integrators.EV_RHO_DOWN):
                new = 0.0 if ev == integrators.EV_RHO_UP else 1.0
                if new != throttle:
                    switches.append(ta.time)
                    throttle = new
                    self.pars[cartesian.PAR_THROTTLE] = throttle
                    self._sync_pars()
                    if len(switches) > self.max_switches:
                        status = Status.TOO_MANY_SWITCHES
                        break
                continue
            status = Status.NON_FINITE
            break
        y = np.array(ta.state)
        if status == Status.OK and not np.all(np.isfinite(y)):
            status = Status.NON_FINITE
        out = Propagation(status, y, switches, u0)
        if record:
            tg = np.asarray(t_grid, float)
            yg = np.full((len(tg), integrators.N_VAR), np.nan)
            ug = np.full(len(tg), np.nan)
            for a, b, thr, c in segments:
                sel = (tg >= a) & (tg <= b)
                if c is None or not np.any(sel):
                    continue
                for k in np.nonzero(sel)[0]:
                    yg[k] = c(tg[k])
                    ug[k] = thr
            out.t_grid, out.y_grid, out.u_grid = tg, yg, ug
        return out

    def _propagate_smooth(self, y0, tf, t_grid) -> Propagation:
        ta = self._ta
        if t_grid is None:
            oc, _, _, _, _, _ = ta.propagate_until(tf, max_steps=self.max_steps)
            yg = None
        else:
            tg = np.unique(np.concatenate([[0.0], np.asarray(t_grid, float), [tf]]))
            oc, _, _, _, _, yg_all = stepping.propagate_grid(ta, tg, self.max_steps)
            keep = np.isin(tg, np.asarray(t_grid, float))
            yg = yg_all[keep]
        y = np.array(ta.state)
        status = Status.OK
        if oc == stepping.STEP_LIMIT:
            status = Status.STEP_BUDGET
        elif oc != stepping.TIME_LIMIT or not np.all(np.isfinite(y)):
            status = Status.NON_FINITE
        out = Propagation(status, y)
        if t_grid is not None and yg is not None:
            out.t_grid = np.asarray(t_grid, float)
            out.y_grid = yg
            out.u_grid = np.array([self.diagnostics(row)[2] for row in yg])
        return out
