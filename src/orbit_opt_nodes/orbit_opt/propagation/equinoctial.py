"""Bang-bang propagation of the MEE indirect system with exact switching events.

Every sign change of the switching function S is a terminal event located by heyoka's
Taylor-series root finding (to machine precision in time); the integration then restarts with
the throttle set from the crossing direction (upward -> full thrust, downward -> coast), never
by blind toggling. Guards make every evaluation finite: mass-ratio and semilatus-rectum floors
are events too; switch count and step count are budgeted; non-finite states are reported.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from orbit_opt.dynamics.equinoctial import PAR_C, PAR_THROTTLE, PAR_U_MAX
from orbit_opt.propagation import equinoctial_integrators, stepping
from orbit_opt.propagation.status import Status


@dataclass
class Arc:
    """One arc of a bang-bang propagation.

    Parameters
    ----------
    powered : bool
        Full thrust (True) or coast.
    t_start : float
        Start [TU, paper 000's canonical time unit], from t = 0.
    t_end : float
        End [TU].
    """
    powered: bool
    t_start: float   # TU
    t_end: float     # TU


@dataclass
class PropagationResult:
    """What MEEPropagator.propagate returns.

    Parameters
    ----------
    status : Status
        Why it stopped (Status.OK: at tf; the guards' events also give MASS_FLOOR, P_FLOOR).
    t : float
        Time reached [TU].
    y : array (14,)
        State x1..x7 and costates lambda1..lambda7 at t (canonical units, x7 = m / m0).
    arcs : list of Arc, optional
        The powered and coast arcs, in order.
    steps : int, optional
        Taylor steps taken.
    segments : list, optional
        (t0, t1, throttle, c_output) per integration segment, if recorded (c_output: heyoka's
        continuous output over [t0, t1] in TU).
    """
    status: Status
    t: float                  # time reached [TU]
    y: np.ndarray             # state + costate at t (14)
    arcs: list = field(default_factory=list)
    steps: int = 0
    segments: list = field(default_factory=list)   # (t0, t1, throttle, c_output) if recorded


@dataclass(frozen=True)
class GuardSettings:
    """The limits that keep every propagation finite (each a terminal event or a budget).

    Parameters
    ----------
    mass_floor : float, optional
        Smallest mass ratio x7 = m / m0 (Status.MASS_FLOOR below it).
    p_floor : float, optional
        Smallest semilatus rectum x1 [DU] (Status.P_FLOOR below it).
    max_switches : int, optional
        Most throttle switches (Status.TOO_MANY_SWITCHES beyond).
    max_steps : int, optional
        Most Taylor steps (Status.STEP_BUDGET beyond).
    """
    mass_floor: float = 0.02
    p_floor: float = 0.05          # DU
    max_switches: int = 60
    max_steps: int = 20000


class MEEPropagator:
    """One compiled integrator (copied from the per-tolerance template) for one thread.

    Paper 000's 14-equation MEE system (dynamics.equinoctial) in canonical units: DU =
    6378.136 km, mu = 1 DU^3/TU^2, mass ratio x7 = m / m0.

    Parameters
    ----------
    u_max : float
        T_max / m0 [DU/TU^2] (Problem.u_max).
    c : float
        Exhaust velocity [DU/TU] (Problem.c).
    tol : float
        heyoka's integration tolerance.
    guards : GuardSettings, optional
        Mass and semilatus-rectum floors, switch and step budgets.
    """

    def __init__(self, u_max: float, c: float, tol: float, guards: GuardSettings = GuardSettings()):
        self.guards = guards
        self.tol = tol
        self._ta = copy.copy(equinoctial_integrators.mee_integrator(tol, guards.mass_floor,
                                                                    guards.p_floor))
        self._ta.pars[PAR_U_MAX] = u_max
        self._ta.pars[PAR_C] = c
        self._diag = equinoctial_integrators.mee_diagnostics()
        self.u_max = u_max
        self.c = c

    def diagnostics(self, y, throttle: float | None = None):
        """(H, S, H0, btl[3]) at a 14-vector y; H uses the optimal throttle for S if None.

        Parameters
        ----------
        y : array (14,)
            State and costates, canonical units.
        throttle : float, optional
            The throttle in {0, 1} to evaluate H with; None: 1 where S > 0, else 0 (eq. 24).

        Returns
        -------
        H : float
            The Hamiltonian H = H0 - u S.
        S : float
            The switching function S = |B^T lambda_y| / x7 + lambda7 / c (eq. 24).
        H0 : float
            Its Keplerian part lambda6 L'.
        btl : array (3,)
            B^T lambda_y, LVLH (r, theta, h) components.
        """
        thr = (1.0 if self.switching(y) > 0 else 0.0) if throttle is None else throttle
        out = self._diag(np.asarray(y, float), pars=np.array([self.u_max, self.c, thr]))
        return out[0], out[1], out[2], out[3:6]

    def switching(self, y) -> float:
        """The switching function S at y (eq. 24; S > 0: full thrust).

        Parameters
        ----------
        y : array (14,)
            State and costates, canonical units.

        Returns
        -------
        float
            S = |B^T lambda_y| / x7 + lambda7 / c.
        """
        out = self._diag(np.asarray(y, float), pars=np.array([self.u_max, self.c, 0.0]))
        return float(out[1])

    def propagate(self, y0, tf: float, record: bool = False) -> PropagationResult:
        """Integrate y0 from t = 0 to tf, throttle bang-bang on the sign of S (eq. 24).

        The initial throttle is that of S(y0); every sign change of S is an event that sets the
        throttle from the crossing direction. An invalid y0 or tf gives Status.INVALID_INPUT at
        t = 0.

        Parameters
        ----------
        y0 : array (14,)
            Initial state and costates, canonical units (x7 = 1 at departure).
        tf : float
            Final time [TU], > 0.
        record : bool, optional
            Keep each segment's continuous output (PropagationResult.segments), for sampling.

        Returns
        -------
        PropagationResult
            Status, time reached, final 14-vector, the arcs and step count.
        """
        y0 = np.asarray(y0, float)
        if not (np.all(np.isfinite(y0)) and math.isfinite(tf) and tf > 0):
            return PropagationResult(Status.INVALID_INPUT, 0.0, y0)
        ta = self._ta
        g = self.guards
        ta.time = 0.0
        ta.state[:] = y0
        ta.reset_cooldowns()
        throttle = 1.0 if self.switching(y0) > 0 else 0.0
        ta.pars[PAR_THROTTLE] = throttle
        arcs = [Arc(throttle > 0, 0.0, 0.0)]
        segments = []
        steps = 0
        status = Status.OK
        while True:
            ev, steps = stepping.next_event(ta, tf, steps, g.max_steps, record, segments, throttle)
            if ev == stepping.END:
                break
            if ev == stepping.BUDGET:
                status = Status.STEP_BUDGET
                break
            if ev in (equinoctial_integrators.EV_SWITCH_ON, equinoctial_integrators.EV_SWITCH_OFF):
                new = 1.0 if ev == equinoctial_integrators.EV_SWITCH_ON else 0.0
                if new != throttle:
                    arcs[-1].t_end = ta.time
                    arcs.append(Arc(new > 0, ta.time, ta.time))
                    throttle = new
                    ta.pars[PAR_THROTTLE] = throttle
                    if len(arcs) > 2 * g.max_switches:
                        status = Status.TOO_MANY_SWITCHES
                        break
                continue
            if ev == equinoctial_integrators.EV_MASS_FLOOR:
                status = Status.MASS_FLOOR
            elif ev == equinoctial_integrators.EV_P_FLOOR:
                status = Status.P_FLOOR
            else:
                status = Status.NON_FINITE
            break
        y = np.array(ta.state)
        if status == Status.OK and not np.all(np.isfinite(y)):
            status = Status.NON_FINITE
        arcs[-1].t_end = ta.time
        if arcs[0].t_end == arcs[0].t_start and len(arcs) > 1:
            arcs.pop(0)
        return PropagationResult(status, ta.time, y, arcs, steps, segments)

    @property
    def throttle(self) -> float:
        """The throttle (0 or 1) the integrator holds now: after propagate, the final arc's."""
        return self._ta.pars[PAR_THROTTLE]
