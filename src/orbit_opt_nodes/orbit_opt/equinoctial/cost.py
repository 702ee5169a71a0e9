"""Auxiliary cost J_mod (paper 000 eq. 31 and the section 5.4 variants) for one individual.

chi = [lambda1_0 .. lambda5_0, lambda7_0, x6_0_rad, tf_s] (costates canonical, tf in s): the
methods' chi, array (8,) in PARAMETER_NAMES order.
lambda6_0 = 0 because x6,0 is free (eq. 12). Residual vector, in order: psi for each
constrained final element (eq. 29), lambda_i,f for each free one (transversality), then the
Hamiltonian term; J_mod is its Euclidean norm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from orbit_opt.equinoctial.batch_cost import BatchEvaluator
from orbit_opt.equinoctial.elements import classical_to_mee
from orbit_opt.equinoctial.problem import PARAMETER_NAMES, Problem
from orbit_opt.propagation.equinoctial import GuardSettings, MEEPropagator, Status

J_PENALTY = 1.0e3   # finite "very large value" of step (g), for eq. (19) and guard failures


@dataclass
class Evaluation:
    """J_mod of one chi and what the propagation found on the way.

    Parameters
    ----------
    j_mod : float
        The auxiliary cost (eq. 31 or its variant); J_PENALTY when the evaluation failed.
    status : Status
        Why the propagation stopped, or LAMBDA7F_NONNEGATIVE (eq. 19 violated), NON_FINITE,
        INVALID_INPUT.
    residuals : array (n_residuals,)
        psi of the constrained elements (eq. 29), lambda_i(t_f) of the free ones, then the
        Hamiltonian term (TransferEvaluator.residual_names); NaN when not reached.
    x7f : float, optional
        Final mass ratio m_f / m0.
    tf_s : float, optional
        Time reached [s].
    h_f : float, optional
        Hamiltonian at t_f (canonical units).
    lambda7_f : float, optional
        lambda7(t_f) (eq. 19 requires < 0).
    powered_arcs : int, optional
        Powered arcs of non-zero length.
    arcs : list, optional
        (powered, t_start_s, t_end_s) per arc [s].
    y_f : array (14,) or None, optional
        Final state and costates, canonical units.
    """
    j_mod: float
    status: Status
    residuals: np.ndarray
    x7f: float = float("nan")
    tf_s: float = float("nan")
    h_f: float = float("nan")
    lambda7_f: float = float("nan")
    powered_arcs: int = 0
    arcs: list = field(default_factory=list)     # (powered, t_start_s, t_end_s)
    y_f: np.ndarray | None = None


def orbit_mee(orbit, du_km: float, nu_rad: float = 0.0) -> np.ndarray:
    """The MEE [p, f, g, h, k, L] of an orbit, p in DU.

    Parameters
    ----------
    orbit : Orbit
        Classical elements (a_km, e, degrees).
    du_km : float
        The distance unit [km].
    nu_rad : float, optional
        True anomaly [rad] that sets L (default 0; the orbit's true_anomaly_deg is not used).

    Returns
    -------
    array (6,)
        [p DU, f, g, h, k, L rad] (elements.classical_to_mee, paper 000 eqs. 1-2).
    """
    d = math.radians
    return classical_to_mee(orbit.a_km / du_km, orbit.e, d(orbit.i_deg), d(orbit.raan_deg),
                            d(orbit.argp_deg), nu_rad)


class TransferEvaluator:
    """Evaluates chi -> J_mod for one problem at one integration tolerance.

    Parameters
    ----------
    problem : Problem
        Paper 000's problem.
    tol : float, optional
        heyoka tolerance; default problem.de.integration_tolerance.
    guards : GuardSettings, optional
        Mass and semilatus-rectum floors, switch and step budgets of the propagator.
    """
    j_penalty = J_PENALTY

    def __init__(self, problem: Problem, tol: float | None = None,
                 guards: GuardSettings = GuardSettings()):
        self.problem = problem
        self.tol = float(tol if tol is not None else problem.de.integration_tolerance)
        self.tu_s = problem.units.tu_s
        self.x0_mee = orbit_mee(problem.initial_orbit, problem.du_km)
        self.target_mee = orbit_mee(problem.final_orbit, problem.du_km)
        self.constrained = list(problem.constrained_final)
        self.prop = MEEPropagator(problem.u_max, problem.c, self.tol, guards)
        self.residual_names = ([f"psi{i + 1}" for i in range(6) if self.constrained[i]]
                               + [f"lambda{i + 1}_f" for i in range(6) if not self.constrained[i]]
                               + ["H_f_term"])
        self.n_residuals = len(self.residual_names)
        self._batch_ev = None

    # ---- chi <-> initial conditions ----------------------------------------------------------
    def initial_state(self, chi) -> np.ndarray:
        """The 14-vector at t = 0 of chi (lambda6_0 = 0, eq. 12; x7 = 1).

        Parameters
        ----------
        chi : array (8,)
            The point (module docstring).

        Returns
        -------
        array (14,)
            [x1..x5 of the initial orbit, x6 = x6_0_rad, x7 = 1, lambda1..lambda7], canonical;
            the costate scaled to unit norm when problem.unit_costate.
        """
        chi = np.asarray(chi, float)
        lam = np.array([chi[0], chi[1], chi[2], chi[3], chi[4], 0.0, chi[5]])
        if self.problem.unit_costate:
            n = np.linalg.norm(lam)
            if n > 0:
                lam = lam / n
        x = np.empty(7)
        x[:5] = self.x0_mee[:5]
        x[5] = chi[6]
        x[6] = 1.0
        return np.concatenate([x, lam])

    def tf_canonical(self, chi) -> float:
        """chi's time of flight in TU.

        Parameters
        ----------
        chi : array (8,)
            The point (module docstring); tf_s last, [s].

        Returns
        -------
        float
            tf_s / TU.
        """
        return float(chi[7]) / self.tu_s

    # ---- cost ----------------------------------------------------------------------------------
    def residuals_at(self, y_f, H: float | None = None) -> tuple[np.ndarray, float]:
        """Residual vector and H at the final state (H given: the batch path computes it
        vectorised).

        The last component is the Hamiltonian term of the cost variant (std: the sample
        standard deviation; inf if it is 0): eq31 H_f / std(|lambda1..6|(t_f)),
        eq31_lambda7_x100 100 H_f / std(|lambda1..5, lambda7|(t_f)), plain_hf H_f.

        Parameters
        ----------
        y_f : array (14,)
            Final state and costates, canonical units.
        H : float, optional
            H(t_f) if already known; default: from the propagator at its current throttle.

        Returns
        -------
        residuals : array (n_residuals,)
            In residual_names order.
        H : float
            H(t_f), canonical units.
        """
        x, lam = y_f[:7], y_f[7:]
        if H is None:
            H, _, _, _ = self.prop.diagnostics(y_f, throttle=self.prop.throttle)
        res = [x[i] - self.target_mee[i] for i in range(6) if self.constrained[i]]
        res += [lam[i] for i in range(6) if not self.constrained[i]]
        variant = self.problem.cost_variant
        if variant == "eq31":
            scale = np.std(np.abs(lam[:6]), ddof=1)
            res.append(H / scale if scale > 0 else math.inf)
        elif variant == "eq31_lambda7_x100":
            scale = np.std(np.abs(np.r_[lam[:5], lam[6]]), ddof=1)
            res.append(100.0 * H / scale if scale > 0 else math.inf)
        else:   # plain_hf
            res.append(H)
        return np.array(res, float), float(H)

    def evaluate(self, chi, record: bool = False) -> Evaluation:
        """J_mod of chi, with the propagation's status, arcs and final state (paper 000 eq. 31).

        J_mod is the Euclidean norm of the residuals when the propagation reached t_f, the
        residuals are finite and lambda7(t_f) < 0 (eq. 19); otherwise J_PENALTY with the status
        saying why.

        Parameters
        ----------
        chi : array (8,)
            The parametric vector, in PARAMETER_NAMES order (canonical costates, x6_0 [rad],
            t_f [s]).
        record : bool, optional
            Keep the propagation's segments (Evaluation.segments), for sampling the trajectory.

        Returns
        -------
        Evaluation
            J_mod and the propagation's findings.
        """
        chi = np.asarray(chi, float)
        nan_res = np.full(self.n_residuals, np.nan)
        if chi.shape != (len(PARAMETER_NAMES),) or not np.all(np.isfinite(chi)):
            return Evaluation(J_PENALTY, Status.INVALID_INPUT, nan_res)
        y0 = self.initial_state(chi)
        r = self.prop.propagate(y0, self.tf_canonical(chi), record=record)
        arcs = [(a.powered, a.t_start * self.tu_s, a.t_end * self.tu_s) for a in r.arcs]
        n_pow = sum(1 for a in r.arcs if a.powered and a.t_end > a.t_start)
        ev = Evaluation(J_PENALTY, r.status, nan_res, x7f=float(r.y[6]), tf_s=r.t * self.tu_s,
                        lambda7_f=float(r.y[13]), powered_arcs=n_pow, arcs=arcs, y_f=r.y)
        if record:
            ev.segments = r.segments
        if r.status != Status.OK:
            return ev
        res, H = self.residuals_at(r.y)
        ev.residuals, ev.h_f = res, H
        if not np.all(np.isfinite(res)):
            ev.status = Status.NON_FINITE
            return ev
        if r.y[13] >= 0.0:
            ev.status = Status.LAMBDA7F_NONNEGATIVE
            return ev
        ev.j_mod = float(np.linalg.norm(res))
        return ev

    def __call__(self, chi) -> float:
        return self.evaluate(chi).j_mod

    def batch(self, rows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows in, (J_mod, residuals, status) out; each row independent (bit-identical
        anywhere). heyoka's SIMD batch integrator, 2.6-3.1x the scalar loop on the same rows
        (bench/evaluator_batch.py); agreement with batch_scalar is tested.

        Parameters
        ----------
        rows : array (n, 8)
            chi rows, in PARAMETER_NAMES order.

        Returns
        -------
        J : array (n,)
            J_mod per row.
        R : array (n, n_residuals)
            Residuals per row.
        S : array (n,) of int32
            Status code per row.
        """
        if self._batch_ev is None:
            self._batch_ev = BatchEvaluator(self)
        return self._batch_ev.batch(rows)

    def batch_scalar(self, rows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """batch() one row at a time through evaluate(); Parameters and Returns as in `batch`."""
        rows = np.atleast_2d(np.asarray(rows, float))
        J = np.empty(len(rows))
        R = np.empty((len(rows), self.n_residuals))
        S = np.empty(len(rows), dtype=np.int32)
        for k, row in enumerate(rows):
            e = self.evaluate(row)
            J[k], R[k], S[k] = e.j_mod, e.residuals, int(e.status)
        return J, R, S
