"""The parametric NLP over chi (paper 001 section 5.4.3): maximise m_f(chi), each value a
converged TPBVP solution.

Two modes of ChiEvaluator:
- law "bang_bang": exact extremals, costate gradients. Internal units, J' = 1 - m_f / m0,
  autonomous CR3BP, t0 = 0 fixed:
      dJ'/dchi = lambda(t0)[:6] . dx0/dchi - lambda(tf)[:6] . dxf/dchi + H(tf) dTOF/dchi
  (lambda(t0) = dJ/dx0, lambda(tf) = -dJ/dx_f for a fixed final state, dJ/dtf = H(tf)).
- law "fuel_exp" at a fixed p: the smoothed extremal family is C-infinity in chi (no arc is
  born or dies), so the NLP can move across the places where a bang-bang arc is born (a rho
  tangency: bang-bang Newton fails there, measured on L1 -> L2, see
  docs/research-log/cr3bp-halo.md). Its m_f(chi) gradient is by central differences
  (the costate formula would give the gradient of the regularised cost, not of m_f).

Evaluation at a new chi is tracked from the nearest converged point: Newton from the
first-order predictor z + dz/dchi dchi (dz/dchi = -J_z^-1 J_chi), halving the step on a
failure, so the optimiser sees a smooth function while the family is continuous.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from orbit_opt.cr3bp.leg import CR3BPRouteOptions, LegResult, LegSolver
from orbit_opt.shooting.family_nlp import Evaluation, maximise, recentred
from orbit_opt.shooting.tracking import track_line


@dataclass
class Point:
    """A converged point of the family: chi and its leg.

    Parameters
    ----------
    chi : array (n,)
        The parametric vector, in the problem's chi_names order.
    res : LegResult
        The converged leg at chi.
    """
    chi: np.ndarray
    res: LegResult
    _dz: np.ndarray | None = None

    @property
    def m_f(self):
        """The point's final mass, a fraction of m0."""
        return self.res.m_f


class ChiEvaluator:
    """m_f(chi) and its gradient for one problem and one law; an archive of converged points.

    The methods' chi : array (n,) is the parametric vector, in the problem's chi_names order
    (TU, rad, km/s); res : LegResult, the converged leg at chi.

    Parameters
    ----------
    problem : HaloToHaloProblem | CircularToHaloProblem | GtoToHaloProblem
        The transfer (boundary(chi), boundary_jacobian(chi), lower(), upper(), periods()).
    route : CR3BPRouteOptions, optional
        The leg route's settings.
    leg : LegSolver, optional
        The shooter (default: one for the problem's spacecraft and constants).
    law : str, optional
        "bang_bang" (exact extremals, costate gradients) or "fuel_exp" (smoothed at p).
    p : float, optional
        The smoothing parameter of "fuel_exp" (eq. 30).

    Raises
    ------
    ValueError
        For another law.
    """

    def __init__(self, problem, route: CR3BPRouteOptions = CR3BPRouteOptions(), leg: LegSolver = None,
                 law: str = "bang_bang", p: float = 1.0):
        if law not in ("bang_bang", "fuel_exp"):
            raise ValueError(f"law must be 'bang_bang' or 'fuel_exp', got {law!r}")
        self.problem = problem
        self.leg = leg or LegSolver(problem.spacecraft, problem.constants)
        self.route = route
        self.law, self.p = law, float(p)
        self.archive: list[Point] = []
        self.lo, self.hi = problem.lower(), problem.upper()
        # phases spanning a whole period (problem.periods(); NaN: none): the NLP's bounds
        # extend one period each way there, the scaling stays the box's
        self.period = np.asarray(problem.periods(), float)
        self.periodic = np.isfinite(self.period)
        self.nsolves = 0

    def nlp_bounds(self) -> list:
        """The NLP's bounds: the problem's box, extended by one period each way on the periodic
        phases (problem.periods()).

        Returns
        -------
        list of (float, float)
            (lo, hi) per chi component, chi units.
        """
        lo = np.where(self.periodic, self.lo - np.nan_to_num(self.period), self.lo)
        hi = np.where(self.periodic, self.hi + np.nan_to_num(self.period), self.hi)
        return list(zip(lo, hi))

    def wrap(self, chi) -> np.ndarray:
        """chi with every periodic phase taken back into [lo, lo + period).

        Parameters
        ----------
        chi : array (n,)
            The point to wrap (class docstring).

        Returns
        -------
        array (n,)
            A copy with the periodic phases wrapped.
        """
        chi = np.array(chi, float)
        k = self.periodic
        chi[k] = self.lo[k] + np.mod(chi[k] - self.lo[k], self.period[k])
        return chi

    def _scaled(self, chi):
        return (np.asarray(chi, float) - self.lo) / (self.hi - self.lo)

    def nearest(self, chi):
        """The archived point nearest to chi (Euclidean in box-scaled chi), or None.

        Parameters
        ----------
        chi : array (n,)
            The query point (class docstring).

        Returns
        -------
        Point or None
            None when the archive is empty.
        """
        if not self.archive:
            return None
        s = self._scaled(chi)
        d = [np.linalg.norm(self._scaled(p.chi) - s) for p in self.archive]
        return self.archive[int(np.argmin(d))]

    def add(self, chi, res):
        """Archive a converged point.

        Parameters
        ----------
        chi, res
            The point and its leg (class docstring).

        Returns
        -------
        Point
            The archived point.
        """
        p = Point(np.array(chi, float), res)
        self.archive.append(p)
        return p

    def solve_at(self, x0, xf, tof, z0) -> LegResult:
        """One Newton solve of the evaluator's law from z0 at fixed boundary states.

        Parameters
        ----------
        x0 : array (6,) or (7,)
            Departure state (synodic, nondimensional; [r, v, m] for a lighter start).
        xf : array (6,)
            Arrival state.
        tof : float
            Time of flight [TU].
        z0 : array (7,)
            The start (e.g. a predictor).

        Returns
        -------
        LegResult
            The leg at the last iterate (bang-bang: LegSolver.bang_bang; fuel_exp: damped Newton
            only).
        """
        self.nsolves += 1
        if self.law == "bang_bang":
            return self.leg.bang_bang(x0, xf, tof, z0)
        # damped Newton only: a failure is cheap and the tracker halves the step (hybr's
        # fallback cost ~1 s per failed step here)
        z, nF, ok, _ = self.leg.newton(x0, xf, tof, z0, "fuel_exp", self.p, method="newton")
        return self.leg.result(x0, xf, tof, z, "fuel_exp", self.p)

    def sensitivity(self, point: Point) -> np.ndarray:
        """dz/dchi (7 x n) at a converged point: -J_z^-1 J_chi (differences).

        Parameters
        ----------
        point : Point
            A converged point (its result is cached on it).

        Returns
        -------
        array (7, n)
            dz/dchi, internal costate units per chi unit (zeros if J_z is singular or the result
            is not finite).
        """
        if point._dz is not None:
            return point._dz
        chi = point.chi
        x0, xf, tof = self.problem.boundary(chi)
        Jz, F0 = self.leg.jacobian(x0, xf, tof, point.res.z, self.law, self.p)
        nz = len(point.res.z)
        Jc = np.empty((nz, len(chi)))
        for j in range(len(chi)):
            h = 1e-7 * (self.hi[j] - self.lo[j])
            cp, cm = chi.copy(), chi.copy()
            cp[j] += h
            cm[j] -= h
            Fp = self.leg.residual(*self.problem.boundary(cp), point.res.z, self.law, self.p)[0]
            Fm = self.leg.residual(*self.problem.boundary(cm), point.res.z, self.law, self.p)[0]
            Jc[:, j] = (Fp - Fm) / (2 * h)
        try:
            dz = -np.linalg.solve(Jz, Jc)
        except np.linalg.LinAlgError:
            dz = np.zeros((nz, len(chi)))
        point._dz = dz if np.all(np.isfinite(dz)) else np.zeros((nz, len(chi)))
        return point._dz

    def track(self, chi, start: Point | None = None, max_halvings: int = 6) -> LegResult:
        """Solution at chi walked from `start` (default: the nearest archived point):
        shooting.tracking.track_line with the first-order predictor z + dz/dchi dchi, steps a
        fraction of the remaining way, at most 100 solves. Not reached: leg.result at chi
        from the last accepted point's z (converged only if that z happens to fit).

        Parameters
        ----------
        chi : array (n,)
            The target (class docstring).
        start : Point, optional
            A converged point to walk from.
        max_halvings : int, optional
            Step halvings before the walk gives up.

        Returns
        -------
        LegResult
            The leg at chi.

        Raises
        ------
        ValueError
            When there is no start (empty archive and none given).
        """
        start = start or self.nearest(chi)
        chi = np.asarray(chi, float)
        if start is None:
            raise ValueError("track needs a converged start point")

        def solve(c, z_pred):
            r = self.solve_at(*self.problem.boundary(c), z_pred)
            return Point(c, r) if r.converged else None

        def predictor(cur, cur_chi, c):
            return cur.res.z + self.sensitivity(cur) @ (c - cur.chi)

        t = track_line(start.chi, start, chi, solve, halvings=max_halvings,
                       step_of="remaining", predictor=predictor, max_tries=100)
        if t.reached:
            return t.state.res
        x0, xf, tof = self.problem.boundary(chi)
        return self.leg.result(x0, xf, tof, t.state.res.z, self.law, self.p)

    def gradient(self, chi, res: LegResult, start: Point | None = None) -> np.ndarray:
        """d m_f / d chi (fraction of m0 per unit of chi): costates (bang-bang) or central
        differences of tracked solutions (smoothed law).

        Parameters
        ----------
        chi, res
            Where the gradient is taken, and its leg (class docstring).
        start : Point, optional
            Not used.

        Returns
        -------
        array (n,)
            d m_f / d chi [m0 per chi unit] (NaN components where a difference side failed).
        """
        if self.law != "bang_bang":
            return self.fd_gradient(chi, res, rel=1e-6)
        return self.costate_gradient(chi, res)

    def costate_gradient(self, chi, res: LegResult) -> np.ndarray:
        """d m_f / d chi from the costates of a bang-bang extremal (the module docstring's formula,
        J' = 1 - m_f / m0), plus the departure-mass term when x0 carries m(chi) (a spiral end).

        Parameters
        ----------
        chi : array (n,)
            Where the gradient is taken (class docstring).
        res : LegResult
            The converged bang-bang leg at chi (z = lambda(t0), y_f, h_f).

        Returns
        -------
        array (n,)
            -dJ'/dchi = d m_f / d chi [m0 per chi unit].
        """
        d0, df, dt = self.problem.boundary_jacobian(chi)
        dJ = res.z[:6] @ d0[:6] - res.y_f[7:13] @ df + res.h_f * dt
        if d0.shape[0] > 6:
            # a departure mass m0(chi) (end of a spiral): m_f = m0 - J, dJ/dm0 = lambda_m(t0)
            dJ = dJ + res.z[6] * d0[6] - d0[6]
        return -dJ

    def fd_gradient(self, chi, res: LegResult, rel=1e-6) -> np.ndarray:
        """Central differences of m_f(chi), each side tracked from res.

        Parameters
        ----------
        chi, res
            Where the differences are centred, and its leg (class docstring).
        rel : float, optional
            Step as a fraction of each component's box width.

        Returns
        -------
        array (n,)
            d m_f / d chi [m0 per chi unit]; NaN where a side did not converge.
        """
        chi = np.asarray(chi, float)
        g = np.zeros(len(chi))
        p0 = Point(chi, res)
        for j in range(len(chi)):
            h = rel * (self.hi[j] - self.lo[j])
            cp, cm = chi.copy(), chi.copy()
            cp[j] += h
            cm[j] -= h
            rp, rm = self.track(cp, p0), self.track(cm, p0)
            if not (rp.converged and rm.converged):
                g[j] = np.nan
                continue
            g[j] = (rp.m_f - rm.m_f) / (2 * h)
        return g


@dataclass
class NlpResult:
    """The result of optimise or optimise_tr.

    Parameters
    ----------
    chi : array (n,)
        The point returned (a periodic phase may lie up to a period outside its box).
    res : LegResult
        Its leg.
    grad : array (n,)
        Its d m_f / d chi [m0 per chi unit].
    nit : int
        SLSQP iterations (all rounds for optimise_tr).
    nfev : int
        Distinct points evaluated (all rounds).
    success : bool
        SLSQP's success flag.
    message : str
        SLSQP's message.
    wall_s : float
        Wall time [s].
    history : list, optional
        (chi, m_f) of the converged evaluations.
    stopped : str or None, optional
        family_nlp.FamilyOptimum.stopped of the (last) round.
    rounds : int, optional
        Rounds run (optimise_tr; 1 for optimise).
    """
    chi: np.ndarray
    res: LegResult
    grad: np.ndarray
    nit: int
    nfev: int
    success: bool
    message: str
    wall_s: float
    history: list = field(default_factory=list)
    stopped: str | None = None
    rounds: int = 1


def optimise(ev: ChiEvaluator, start: Point, maxiter: int = 60, ftol: float = 1e-12,
             max_step: float | None = None, halvings: int = 6,
             stall_gain: float | None = None, stall_evaluations: int = 4) -> NlpResult:
    """Maximise m_f over chi in the problem's box from a converged point (SLSQP in chi
    scaled to [0, 1]; a failed evaluation returns a large cost so the line search backs
    off). max_step: optional box around the start (scaled units) for the whole run;
    halvings: a point the tracking does not reach with steps down to 2^-halvings of the way
    counts as failed. The driver is shooting.family_nlp.maximise; each point is tracked from
    the last converged one; the best converged point seen (the start included) is returned
    when the final one is worse or failed.

    Parameters
    ----------
    ev : ChiEvaluator
        The evaluator (its law sets the family: bang-bang or smoothed).
    start : Point
        A converged start.
    maxiter : int, optional
        SLSQP iterations.
    ftol : float, optional
        SLSQP's ftol (m_f in m0 units).
    max_step : float, optional
        Trust-box half-width, scaled chi.
    halvings : int, optional
        Tracking halvings before a point counts as failed.
    stall_gain, stall_evaluations : optional
        family_nlp.maximise's stall rule (gain in m0 units; None: off).

    Returns
    -------
    NlpResult
        The point and how SLSQP ended.
    """
    t0 = time.perf_counter()
    lo, hi = ev.lo, ev.hi
    last = [start]

    def evaluate(chi):
        r = ev.track(chi, last[0], max_halvings=halvings)
        if not r.converged:
            return Evaluation(False, payload=r)
        last[0] = ev.add(chi, r)
        g = ev.gradient(chi, r)
        if not np.all(np.isfinite(g)):
            g = np.nan_to_num(g)
        return Evaluation(True, r.m_f, g, r)

    o = maximise(evaluate, start.chi, ev.nlp_bounds(), hi - lo, offset=lo,
                 trust_radius=max_step, maxiter=maxiter, ftol=ftol, failed_cost=1e3,
                 key_decimals=14, t_start=t0, best0=(start.chi, Evaluation(True, start.m_f,
                                                                          None, start.res)),
                 keep="if_not_worse", clip_final=True, stall_gain=stall_gain,
                 stall_evaluations=stall_evaluations)
    chi, r = o.chi, o.payload
    hist = [(c, v) for c, v, ok in o.history if ok]
    return NlpResult(chi, r, ev.gradient(chi, r), o.nit, o.evaluations, o.success, o.message,
                     time.perf_counter() - t0, hist, o.stopped)


def optimise_tr(ev: ChiEvaluator, start: Point, radius: float = 0.03, rounds: int = 8,
                maxiter: int = 25, ftol: float = 1e-12, min_gain: float = 1e-9,
                halvings: int = 6, stop_failed: float | None = None,
                limit_gain: float | None = 1e-4, stall_gain: float | None = None,
                stall_evaluations: int = 4, max_radius: float | None = None,
                min_radius: float | None = None) -> NlpResult:
    """SLSQP in a box of half-width `radius` (scaled chi) around the current point,
    re-centred while the result sits on the box edge: keeps every tracked step short (the
    extremal families are strongly nonlinear in chi: a 1 % step leaves a predictor
    residual ~0.1 on L1 -> L2). Also re-centred after a round that ended on SLSQP's
    iteration limit inside the box having gained at least limit_gain (m_f in m0 units;
    None: never): such a round has not converged, it ran out of iterations (circular seed
    7: the first round gained 1.9 kg and stopped at 1469.29 kg; re-centring reaches 1483.25
    kg). With 1e-5 instead, an L1 -> L2 candidate ran 230 evaluations instead of 87 for
    +0.012 kg. halvings: see optimise. stop_failed: also stop after a
    round in which at least this fraction of the evaluations failed (the edge it ended on is
    the family's, e.g. an arc-birth tangency, not the box's); None: off. A phase of
    ev.periodic may end up to a period beyond its box (ChiEvaluator.nlp_bounds): callers
    store ev.wrap(chi).

    Parameters
    ----------
    ev, start, ftol
        As in `optimise`.
    radius : float, optional
        The box half-width, scaled chi.
    rounds : int, optional
        Most rounds.
    maxiter : int, optional
        SLSQP iterations per round.
    min_gain : float, optional
        Smallest gain of a round that continues [m0 units].
    halvings : int, optional
        As in `optimise`.
    stop_failed : float or None, optional
        Fraction of failed evaluations that stops.
    limit_gain : float or None, optional
        Gain [m0 units] that continues after a round stopped by its iteration limit.
    stall_gain, stall_evaluations : optional
        Each round's stall rule (as in `optimise`); a stalled round is re-centred while it
        gained at least min_gain.
    max_radius, min_radius : float, optional
        The adaptive box's bounds (family_nlp.recentred; None: radius, a fixed box).

    Returns
    -------
    NlpResult
        The last round's result, with nit, nfev and history the totals and wall_s the whole
        run's.
    """
    t0 = time.perf_counter()
    o = recentred(lambda cur, rad: optimise(ev, cur, maxiter=maxiter, ftol=ftol, max_step=rad,
                                            halvings=halvings, stall_gain=stall_gain,
                                            stall_evaluations=stall_evaluations),
                  start, scaled=ev._scaled, periodic=ev.periodic, radius=radius, rounds=rounds,
                  maxiter=maxiter, gain=lambda o, cur: o.res.m_f - cur.m_f,
                  next_start=lambda o: Point(np.array(o.chi), o.res), min_gain=min_gain,
                  limit_gain=limit_gain, stop_failed=stop_failed, max_radius=max_radius,
                  min_radius=min_radius)
    o.wall_s = time.perf_counter() - t0
    return o
