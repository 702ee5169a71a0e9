"""Local refinement of a DE best (paper 000 section 4.2, then a shooting polish).

1. Nelder-Mead on J_mod (the paper's fminsearch), in bound-normalised coordinates.
2. Shooting: scipy least_squares on the TPBVP conditions (psi = 0, lambda6_f = 0, H_f = 0)
   plus the costate normalisation |[lambda1..5, lambda7]_0| = 1, which removes the scale
   freedom of the costates and makes the system square (8 equations, 8 unknowns).
Both stages run at the refinement integration tolerance. chi (and a start chi0) is everywhere
the parametric vector, array (8,) in PARAMETER_NAMES order (equinoctial.cost).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize

from orbit_opt.equinoctial.cost import J_PENALTY, Evaluation, TransferEvaluator
from orbit_opt.equinoctial.families import FixedTimeShooting, free_time_extremal
from orbit_opt.equinoctial.fixed_structure import StructuredShooting, structure_from_chi
from orbit_opt.equinoctial.problem import Problem
from orbit_opt.propagation.status import Status


@dataclass
class RefineResult:
    """A refined chi with its evaluation and the stages that led to it.

    Parameters
    ----------
    chi : array (8,)
        The refined point (module docstring).
    evaluation : Evaluation
        Its evaluation at the refinement tolerance.
    stages : list, optional
        (stage name, J_mod after, evaluations) per stage, in order.
    """
    chi: np.ndarray
    evaluation: Evaluation
    stages: list = field(default_factory=list)   # (stage name, J_mod after, evaluations)

    @property
    def residual_norm(self) -> float:
        """The Euclidean norm of the evaluation's residuals (J_mod when it is finite)."""
        return float(np.linalg.norm(self.evaluation.residuals))


def normalise_costate(chi) -> np.ndarray:
    """chi with its six costate components [lambda1..5, lambda7]_0 scaled to unit norm.

    Parameters
    ----------
    chi : array (8,)
        The point to normalise (module docstring).

    Returns
    -------
    array (8,)
        A copy; unchanged if the costate is zero.
    """
    chi = np.array(chi, float)
    n = np.linalg.norm(chi[:6])
    if n > 0:
        chi[:6] /= n
    return chi


class Refiner:
    """Paper 000's local refinement of a DE point: Nelder-Mead, then shooting polishes.

    Works on the unit-costate version of the problem (Problem.with_unit_costate).

    Parameters
    ----------
    problem, tol
        As in cost.TransferEvaluator, tol's default problem.refinement.integration_tolerance.
    """
    def __init__(self, problem: Problem, tol: float | None = None):
        self.problem = problem = problem.with_unit_costate()
        self.ev = TransferEvaluator(problem, tol=tol or problem.refinement.integration_tolerance)
        self.free = [i for i, c in enumerate(problem.constrained_final) if not c]
        self.lo = np.array(problem.lower)
        self.hi = np.array(problem.upper)
        self.span = self.hi - self.lo

    def _to_z(self, chi):
        return (np.asarray(chi, float) - self.lo) / self.span

    def _to_chi(self, z):
        return self.lo + np.asarray(z, float) * self.span

    def nelder_mead(self, chi0, max_iterations: int) -> tuple[np.ndarray, int]:
        """Nelder-Mead on J_mod (the paper's fminsearch), in bound-normalised coordinates.

        Parameters
        ----------
        chi0 : array (8,)
            The start (module docstring; its costate normalised first).
        max_iterations : int
            Iterations at most (function evaluations at most twice that).

        Returns
        -------
        chi : array (8,)
            The last simplex best.
        nfev : int
            J_mod evaluations.
        """
        z0 = self._to_z(normalise_costate(chi0) if self.problem.unit_costate else chi0)
        z0 = np.clip(z0, 0.0, 1.0)
        n = len(z0)
        # a small initial simplex: the DE best is already close (1e-4 of the width moves arcs)
        simplex = [z0] + [z0 + 1e-3 * np.eye(n)[i] * (1 if z0[i] < 0.999 else -1)
                          for i in range(n)]
        res = minimize(lambda z: self.ev(self._to_chi(z)), z0, method="Nelder-Mead",
                       bounds=[(0.0, 1.0)] * n,
                       options=dict(maxiter=max_iterations, maxfev=2 * max_iterations,
                                    initial_simplex=np.array(simplex), xatol=1e-13,
                                    fatol=1e-15, adaptive=True))
        return self._to_chi(res.x), int(res.nfev)

    def shooting_residuals(self, chi) -> np.ndarray:
        """[psi, free-element costates at t_f, S(0), |lambda_0| - 1].

        H is constant, H = H(0) = -u_max throttle(0) S(0) (lambda6_0 = 0), so H_f = 0 holds
        iff the transfer starts on a coast or exactly at a switch. An initial coast only shifts
        x6_0 and t_f (the costates are constant on it), so S(0) = 0 picks the representative
        with a zero-length initial coast: it states H_f = 0 smoothly and removes the shift
        degeneracy, where the H_f row itself has a kink at S(0) = 0 that stalls Newton steps.

        Parameters
        ----------
        chi : array (8,)
            The point (module docstring), not normalised first (|lambda_0| - 1 is a residual).

        Returns
        -------
        array (n_residuals + 1,)
            The square system's residual (canonical units); J_PENALTY everywhere when the
            propagation failed.
        """
        e = self.ev.evaluate(chi)
        norm = np.linalg.norm(np.asarray(chi[:6], float)) - 1.0
        if e.status not in (Status.OK, Status.LAMBDA7F_NONNEGATIVE):
            return np.full(self.ev.n_residuals + 1, J_PENALTY)
        s0 = self.ev.prop.switching(self.ev.initial_state(chi))
        r = np.r_[e.residuals[:-1], s0, norm]
        if e.arcs and not e.arcs[-1][0] and self.free and e.y_f is not None:
            # Ending on a coast, H = 0 makes lambda6_f = 0 automatic and t_f degenerate
            # (stretching the final coast changes nothing); S(t_f) = 0 picks the
            # representative with a zero-length final coast and keeps the system square.
            r[sum(self.problem.constrained_final)] = self.ev.prop.switching(e.y_f)
        return r

    def shoot(self, chi0, tol: float, rounds: int = 6) -> tuple[np.ndarray, int]:
        """Square shooting system solved by alternating trust-region (bounded) and
        Levenberg-Marquardt least squares, while each round still improves.

        Alternating helps at this problem's kinks (arc structure changes, zero-length arcs),
        where one method's trust region collapses and the other's step still makes progress.
        t_f is scaled by 1000 s. A point is kept only if it is better and inside the bounds.

        Parameters
        ----------
        chi0 : array (8,)
            The start (module docstring).
        tol : float
            Residual norm at which to stop.
        rounds : int, optional
            Rounds of (trf, lm) at most; a round that does not cut the norm by 10 % ends it.

        Returns
        -------
        chi : array (8,)
            The best point (unit costate, x6_0 wrapped to [-pi, pi)).
        nfev : int
            Residual evaluations.
        """
        chi = normalise_costate(chi0)
        best = float(np.linalg.norm(self.shooting_residuals(chi)))
        x_scale = np.r_[np.ones(7), 1000.0]
        nfev = 0
        for _ in range(rounds):
            before = best
            for method in ("trf", "lm"):
                kw = dict(bounds=(self.lo, self.hi)) if method == "trf" else {}
                res = least_squares(self.shooting_residuals, np.clip(chi, self.lo, self.hi),
                                    method=method, x_scale=x_scale, diff_step=1e-8, xtol=1e-15,
                                    ftol=1e-15, gtol=1e-15, max_nfev=300, **kw)
                nfev += int(res.nfev)
                cand = normalise_costate(res.x)
                cand[6] = (cand[6] + np.pi) % (2 * np.pi) - np.pi     # x6_0 is an angle
                val = float(np.linalg.norm(self.shooting_residuals(cand)))
                if val < best and np.all(cand >= self.lo) and np.all(cand <= self.hi):
                    chi, best = cand, val
                if best <= tol:
                    return chi, nfev
            if not best < 0.9 * before:
                break
        return chi, nfev

    def refine(self, chi0, *, nelder_mead_iterations: int | None = None,
               shooting_tolerance: float | None = None) -> RefineResult:
        """Nelder-Mead, shooting, then the structured and fixed-time polishes while above the
        tolerance; each stage's point is kept only if it does not raise J_mod.

        Parameters
        ----------
        chi0 : array (8,)
            The start (e.g. a DE individual; module docstring).
        nelder_mead_iterations : int, optional
            Default problem.refinement.nelder_mead_max_iterations (0: no Nelder-Mead).
        shooting_tolerance : float, optional
            Default problem.refinement.shooting_tolerance.

        Returns
        -------
        RefineResult
            The best chi, its evaluation and the stages.
        """
        s = self.problem.refinement
        it = s.nelder_mead_max_iterations if nelder_mead_iterations is None else nelder_mead_iterations
        tol = s.shooting_tolerance if shooting_tolerance is None else shooting_tolerance
        chi = np.asarray(chi0, float)
        stages = [("start", self.ev(chi), 0)]
        if it > 0:
            cand, n = self.nelder_mead(chi, it)
            j = self.ev(cand)
            if j <= stages[-1][1]:
                chi = cand
            stages.append(("nelder_mead", min(j, stages[-1][1]), n))
        cand, n = self.shoot(chi, tol)
        j = self.ev(cand)
        if j <= stages[-1][1]:
            chi = cand
        stages.append(("shooting", min(j, stages[-1][1]), n))
        for name, stage in (("structured", self.structured_polish),
                            ("fixed_time", self.fixed_time_polish)):
            if stages[-1][1] <= tol:
                break
            cand, n = stage(chi)
            j = self.ev(cand) if cand is not None else np.inf
            if j < stages[-1][1]:
                chi = cand
            stages.append((name, min(j, stages[-1][1]), n))
        return RefineResult(chi, self.ev.evaluate(chi), stages)

    def structured_polish(self, chi) -> tuple[np.ndarray | None, int]:
        """Free-time shooting with this point's switching structure fixed (fixed_structure.py):
        smooth, so it converges where the event-based system kinks. Kept only if the
        structure checks out (S of the right sign on every arc).

        Parameters
        ----------
        chi : array (8,)
            The point to polish (module docstring), its switching structure kept.

        Returns
        -------
        chi : array (8,) or None
            The polished point, or None (no structure, a violated structure, or outside the
            bounds).
        calls : int
            Residual evaluations.
        """
        sh = StructuredShooting(self.problem, self.ev.tol)
        u0 = structure_from_chi(sh, chi)
        if u0 is None:
            return None, 0
        calls = _count_residual_calls(sh)
        pt = sh.solve(u0)
        inside = np.all(pt.chi >= self.lo) and np.all(pt.chi <= self.hi)
        if pt.violation is not None or not inside:
            return None, calls[0]
        return pt.chi, calls[0]

    def fixed_time_polish(self, chi) -> tuple[np.ndarray, int]:
        """Smooth fixed-t_f shooting, then a secant walk on H(t_f) = 0 along its family.

        The free-time system floors near 1e-8 at its S(0)/S(t_f) kinks; with t_f fixed the
        7 x 7 system is smooth and reaches ~1e-13 (see families.py).

        Parameters
        ----------
        chi : array (8,)
            The point to polish (module docstring), at its own t_f first.

        Returns
        -------
        chi : array (8,)
            The lowest-J_mod point found (at t_f, on the H = 0 walk, or 10-300 s later).
        calls : int
            Residual evaluations.
        """
        sh = FixedTimeShooting(self.problem, self.ev.tol)
        calls = _count_residual_calls(sh)
        chi = np.asarray(chi, float)
        here = sh.solve(chi[:7], float(chi[7]))
        found = [here, free_time_extremal(sh, chi, max_step_s=100.0, start=here)]
        # Just past a free-time extremal that ends at a switch, the family ends on a coast,
        # where H = 0 holds identically; LM converges there while it stalls at the kink.
        for d in (10.0, 30.0, 100.0, 300.0):
            if chi[7] + d <= self.hi[7]:
                found.append(sh.solve(here.z, float(chi[7]) + d))
        best = min((p for p in found if p is not None), key=lambda p: p.evaluation.j_mod)
        return best.chi, calls[0]


def _count_residual_calls(shooter) -> list:
    """Wrap shooter.residuals so each call is counted; returns the one-element counter."""
    calls = [0]
    inner = shooter.residuals

    def counted(*args):
        calls[0] += 1
        return inner(*args)
    shooter.residuals = counted
    return calls
