"""One CR3BP low-thrust leg at fixed boundary states and time of flight (paper 001 §5.3-5.4.3).

Internal units: CR3BP length and time units of the system, mass unit m0 (so m(t0) = 1).
Unknowns z = lambda(t0) = [lambda_r (3), lambda_v (3), lambda_m] (energy: the first six).
Residual (eq. 47): [r(tf) - r_f, v(tf) - v_f, lambda_m(tf)] (energy: the first six).

Dynamics, costates and the switching events are those of dynamics/cartesian.py with
gravity="cr3bp" (eqs. 31-41), propagated by propagation/cartesian.LegPropagator (heyoka,
rho events located inside the Taylor steps, so 0.02-TU arcs are seen). The Newton solves,
the fuel start and the smoothing continuation are the ones every dynamics uses
(shooting/newton.py, shooting/smoothing.py); this module brings the CR3BP boundary
conditions, the unknowns and the ACT multistart of the energy stage.

Route (section 5.4.3, steps 2-4):
1. energy-optimal leg (eqs. 25-29) from zero costates and from starts drawn in the ACT
   variables (eq. 43, act.py) inside the given box (Table 10's by default); the distinct
   converged solutions are ranked by their energy-optimal final mass;
2. fuel start: k [lambda_r, lambda_v]_energy with lambda_m0 from a few values
   (shooting/smoothing.fuel_starts), ranked by residual at p = 1, Newton on the best;
3. smoothing continuation, eq. (30) exponential law, from p = 1, doubling, with refinement
   of a failed step; 4. bang-bang (eq. 12) from the first p = 2^k >= 8 from which it
   converges (`to_bang_bang`), else from the highest p that converged.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from orbit_opt.cr3bp.act import act_to_costates
from orbit_opt.cr3bp.earth_moon import EARTH_MOON, SystemConstants
from orbit_opt.propagation.cartesian import LegPropagator
from orbit_opt.shooting import newton, smoothing
from orbit_opt.shooting.smoothing import RouteOptions
from orbit_opt.spacecraft import Spacecraft

# Table 10 box for the ACT variables (beta, beta_dot, gamma, gamma_dot, Lambda, Lambda_dot)
TABLE10_ACT_LOWER = (-0.5, -10.0, -0.5, -10.0, 0.0, -0.1)
TABLE10_ACT_UPPER = (0.5, 10.0, 0.5, 10.0, 0.1, 0.1)


@dataclass(frozen=True)
class CR3BPRouteOptions(RouteOptions):
    """Settings of the CR3BP leg route (LegSolver.solve and its stages): shooting.smoothing's
    RouteOptions with the CR3BP's defaults, plus the energy stage's and the walk's own.

    Parameters
    ----------
    act_lower, act_upper : tuple of 6 float, optional
        Box of the ACT variables (beta, beta_dot, gamma, gamma_dot, Lambda, Lambda_dot) for
        the energy starts (eq. 43; default Table 10's, internal units).
    energy_starts : int, optional
        ACT samples tried for the energy problem.
    energy_keep : int, optional
        Distinct energy solutions carried to the fuel stage.
    lambda_m0_values : tuple of float, optional
        lambda_m(t0) values of the fuel starts.
    scale_factors : tuple of float, optional
        Factors of k0 of the fuel starts (smoothing.fuel_starts).
    newton_tries : int, optional
        Best-ranked fuel starts tried.
    p_max : float, optional
        Last p of the smoothing continuation (eq. 30).
    min_step_ratio : float, optional
        Refinement floor on p_try / p_done.
    bang_bang_from : float, optional
        Lowest p of the walk from which to_bang_bang tries the bang-bang problem (then at
        every target p = 2^k; inf: only from the end of the walk).
    regrow : float or None, optional
        Step control after a refinement (smoothing.continue_smoothing).
    hybr_below : float, optional
        hybr after a failed damped Newton only on steps p_try / p_done below this.
    max_jump : float, optional
        Refuse a continuation step whose |d m_f / d ln p| exceeds this times the previous
        step's (smoothing.jumped).
    tof_walk_steps : int, optional
        Steps of the fuel start's walk toward the TOF upper bound (tof_walk.fly; 0: off).
    ftol : float, optional
        Not read by LegSolver (its Newton solves accept |F| < 1e-10).
    seed : int, optional
        Seed of the ACT samples.
    """
    act_lower: tuple = TABLE10_ACT_LOWER
    act_upper: tuple = TABLE10_ACT_UPPER
    energy_starts: int = 24            # ACT samples tried for the energy problem
    energy_keep: int = 3               # distinct energy solutions carried to the fuel stage
    lambda_m0_values: tuple = (0.5, 0.2, 0.8, 0.1, 0.9, 0.02)
    scale_factors: tuple = (1.0, 0.5, 2.0, 0.25, 4.0)
    newton_tries: int = 4
    p_max: float = 1024.0
    min_step_ratio: float = 1.05
    # lowest p of the walk from which LegSolver.to_bang_bang tries the bang-bang problem
    # (then at every target p = 2^k; inf: only from the end of the walk)
    bang_bang_from: float = 8.0
    regrow: float | None = 2.0         # step control after a refinement (continue_smoothing)
    hybr_below: float = 1.1            # hybr after a failed damped Newton only on shorter steps
    max_jump: float = 20.0             # continuation: refuse a step whose d m_f / d ln p jumps
    # a failed fuel start walks the energy solution toward the TOF upper bound in this many
    # steps, trying again after each (tof_walk.fly; 0: off)
    tof_walk_steps: int = 8
    ftol: float = 1e-10
    seed: int = 1


@dataclass
class _Solved:
    """LegSolver.newton's tuple as a result for smoothing.first_converged."""
    z: np.ndarray
    residual_norm: float
    converged: bool
    propagation: object


@dataclass
class LegResult:
    """One solved (or failed) leg, internal units.

    Parameters
    ----------
    converged : bool
        |F| < 1e-10 with a successful propagation.
    law : str
        The law it was solved with ("bang_bang", "fuel_exp", ...; "none" when nothing
        converged).
    z : array (7,)
        lambda(t0) (internal units; with multiple shooting, followed by the node 14-vectors).
    m_f : float
        Final mass, a fraction of m0.
    residual_norm : float
        |F| at z.
    switch_times : list of float, optional
        Throttle switches [TU from t0].
    initial_throttle : float, optional
        The throttle at t0 (0 or 1).
    y_f : array (14,) or None, optional
        [r, v, m, lambda] at tf.
    h_f : float, optional
        Hamiltonian at tf (internal units).
    p : float or None, optional
        The smoothing parameter of a fuel-law result (None for bang-bang).
    stages : list, optional
        (stage, p, converged, m_f, wall_s) per stage of the route.
    """
    converged: bool
    law: str
    z: np.ndarray                   # internal lambda(t0) (7)
    m_f: float                      # internal (fraction of m0)
    residual_norm: float
    switch_times: list = field(default_factory=list)    # TU from t0
    initial_throttle: float = 0.0
    y_f: np.ndarray | None = None   # 14-vector at tf
    h_f: float = float("nan")       # Hamiltonian at tf (internal)
    p: float | None = None
    stages: list = field(default_factory=list)   # (stage, p, converged, m_f, wall_s)


class LegSolver:
    """Shooting for CR3BP legs of one spacecraft in one system (internal units).

    Parameters
    ----------
    spacecraft : Spacecraft
        m0 [kg], T_max [N], Isp [s].
    constants : SystemConstants, optional
        The CR3BP system (default EARTH_MOON); T_max and c are converted to its units.
    tol : float, optional
        heyoka's integration tolerance.
    max_steps : int, optional
        Taylor steps per propagation.
    fd_step : float, optional
        Relative step of the difference Jacobians (newton.fd_jacobian).
    """

    def __init__(self, spacecraft: Spacecraft, constants: SystemConstants = EARTH_MOON,
                 tol: float = 1e-13, max_steps: int = 2000, fd_step: float = 1e-7):
        self.sc = spacecraft
        self.constants = constants
        self.mu = constants.mu
        self.T = constants.thrust(spacecraft)
        self.c = constants.exhaust_velocity(spacecraft)
        self.tol = tol
        self.fd_step = fd_step
        self._props = {}
        self._max_steps = max_steps

    def propagator(self, law: str, p: float = 1.0) -> LegPropagator:
        """The compiled propagator of a law (one per law, reused), set to p for the fuel laws.

        Parameters
        ----------
        law, p
            As in residual.

        Returns
        -------
        LegPropagator
            The propagator (CR3BP gravity, internal units).
        """
        if law not in self._props:
            self._props[law] = LegPropagator("cr3bp", law, self.tol, self.mu, self.T, self.c,
                                             1.0, max_switches=200, max_steps=self._max_steps)
        pr = self._props[law]
        if law in ("fuel_exp", "fuel_atan"):
            pr.set_p(p)
        return pr

    # -- residual and Newton ---------------------------------------------------------------
    @staticmethod
    def initial(x0, z) -> np.ndarray:
        """14-vector at t0: x0 is [r, v] (m = 1, the mass unit m0) or [r, v, m] (a leg that
        starts lighter, e.g. at the end of a spiral).

        Parameters
        ----------
        x0 : array (6,) or (7,)
            As in residual.
        z : array (6,) or (7,)
            lambda(t0); without lambda_m (energy) it is 0.

        Returns
        -------
        array (14,)
            [r, v, m, lambda_r, lambda_v, lambda_m].
        """
        z = np.asarray(z, float)
        x0 = np.asarray(x0, float)
        lm = z[6] if len(z) > 6 else 0.0
        m = x0[6] if len(x0) > 6 else 1.0
        return np.concatenate([x0[:6], [m], z[:6], [lm]])

    @staticmethod
    def n_unknowns(law: str) -> int:
        """Shooting unknowns: lambda_r, lambda_v (energy) and lambda_m (fuel laws).

        Parameters
        ----------
        law : str
            As in residual.

        Returns
        -------
        int
            6 for the energy laws, 7 otherwise.
        """
        return 6 if law.startswith("energy") else 7

    def lift(self, x0, tof, z, law, p=1.0) -> np.ndarray:
        """z (at least n_unknowns(law) long, or the t0 costates) -> the shooting unknowns.

        Parameters
        ----------
        x0, tof, law, p
            As in residual.
        z : array
            Unknowns or costates (a longer vector is cut).

        Returns
        -------
        array (n_unknowns(law),)
            The first n_unknowns(law) components.
        """
        return np.asarray(z, float)[:self.n_unknowns(law)]

    def fuel_guess(self, x0, tof, z_energy, k, lambda_m0) -> np.ndarray:
        """Fuel-law unknowns from an energy solution: k [lambda_r, lambda_v]_E, lambda_m0.

        Parameters
        ----------
        x0, tof
            As in residual.
        z_energy : array (6,)
            The energy solution's lambda(t0).
        k : float
            Scale of the energy costates.
        lambda_m0 : float
            lambda_m(t0).

        Returns
        -------
        array (7,)
            The fuel start.
        """
        return np.concatenate([k * np.asarray(z_energy[:6], float), [lambda_m0]])

    def propagate(self, x0, z, tof: float, law: str, p: float = 1.0, t_grid=None):
        """Propagate the leg from x0 with costates z over tof.

        Parameters
        ----------
        x0, tof, law, p
            As in residual.
        z : array (6,) or (7,)
            lambda(t0).
        t_grid : array, optional
            Sample times [TU].

        Returns
        -------
        Propagation
            The final 14-vector, status, switch times and samples.
        """
        return self.propagator(law, p).propagate(self.initial(x0, z), tof, t_grid)

    def residual(self, x0, xf, tof, z, law, p=1.0):
        """The shooting residual (eq. 47): [r(tf) - r_f, v(tf) - v_f(, lambda_m(tf))].

        Parameters
        ----------
        x0 : array (6,) or (7,)
            Departure [r, v] (m = 1) or [r, v, m] (m in m0 units), synodic, nondimensional.
        xf : array (6,)
            Arrival [r, v], synodic, nondimensional.
        tof : float
            Time of flight [TU].
        z : array (n_unknowns(law),)
            lambda(t0).
        law : str
            "energy", "energy_mass", "fuel_exp", "fuel_atan" or "bang_bang".
        p : float, optional
            Smoothing parameter of the fuel laws (eq. 30).

        Returns
        -------
        F : array (6,) or (7,)
            The residual, internal units (1e3 everywhere when the propagation failed).
        propagation : Propagation
            The propagation at z.
        """
        n = self.n_unknowns(law)
        pr = self.propagate(x0, z, tof, law, p)
        if not pr.ok:
            return np.full(n, 1e3), pr
        F = pr.y[0:6] - np.asarray(xf, float)
        if n == 7:
            F = np.concatenate([F, [pr.y[13]]])
        return F, pr

    def jacobian(self, x0, xf, tof, z, law, p=1.0, F0=None, central=None):
        """Difference d F / d z (n x n) and F(z). Central differences for bang-bang by
        default: a shallow thrust arc (rho ~ -1e-3) makes the residual strongly curved and
        the Jacobian ill-conditioned (~5e4), so forward-difference errors of 3e-4 per
        column would cut Newton to linear convergence at rate ~0.1.

        Parameters
        ----------
        x0, xf, tof, z, law, p
            As in residual.
        F0 : array, optional
            F(z) if known.
        central : bool, optional
            Central differences (default: for bang-bang only).

        Returns
        -------
        J : array (n, n)
            dF/dz.
        F0 : array (n,)
            F(z).
        """
        z = self.lift(x0, tof, z, law, p)
        if central is None:
            central = law == "bang_bang"
        return newton.fd_jacobian(lambda v: self.residual(x0, xf, tof, v, law, p), z, F0,
                                  self.fd_step, floor=1e-3, central=central)

    def newton(self, x0, xf, tof, z0, law, p=1.0, max_nfev=60, method="auto"):
        """(z, |F|, converged, propagation) from z0.

        method "hybr": MINPACK's trust-region dogleg (global, used from far starts);
        "newton": damped Newton with a fresh difference Jacobian every iteration and a
        backtracking line search on |F| (fast and reliable near a solution, also across
        the kinks of the bang-bang residual); "auto": newton for bang-bang and the
        continuation (warm starts), hybr otherwise.

        Parameters
        ----------
        x0, xf, tof, law, p
            As in residual.
        z0 : array
            The start (lift cuts it to n_unknowns(law)).
        max_nfev : int, optional
            hybr's F evaluations (damped Newton: max(4, max_nfev // 3) iterations).
        method : str, optional
            "auto", "hybr" or "newton".

        Returns
        -------
        z : array (n,)
            The last iterate.
        norm : float
            |F(z)|.
        converged : bool
            |F| < 1e-10 with a successful propagation.
        propagation : Propagation
            The propagation at z.
        """
        z0 = self.lift(x0, tof, z0, law, p)
        if method == "auto":
            method = "newton" if law in ("bang_bang",) else "hybr"
        if method == "newton":
            return self._damped_newton(x0, xf, tof, z0, law, p, max_iter=max(4, max_nfev // 3))

        z = newton.hybrid(lambda v: self.residual(x0, xf, tof, v, law, p), z0,
                          lambda v, F0: self.jacobian(x0, xf, tof, v, law, p, F0=F0)[0],
                          max_nfev=max_nfev)
        F, pr = self.residual(x0, xf, tof, z, law, p)
        nF = float(np.linalg.norm(F))
        if pr.ok and 1e-10 <= nF < 1e-6:     # hybr stagnating close to the root: polish
            return self._damped_newton(x0, xf, tof, z, law, p, max_iter=8)
        return z, nF, bool(pr.ok and nF < 1e-10), pr

    def _damped_newton(self, x0, xf, tof, z, law, p, max_iter=20):
        z, F, pr = newton.damped(lambda v: self.residual(x0, xf, tof, v, law, p),
                                 lambda v, F: self.jacobian(x0, xf, tof, v, law, p, F)[0],
                                 z, max_iter=max_iter)
        nF = float(np.linalg.norm(F))
        return z, nF, bool(pr.ok and nF < 1e-10), pr

    # -- diagnostics --------------------------------------------------------------------------
    def hamiltonian(self, y, law: str, p: float = 1.0) -> float:
        """The Hamiltonian at y for a law (internal units).

        Parameters
        ----------
        y : array (14,)
            [r, v, m, lambda].
        law, p
            As in residual.

        Returns
        -------
        float
            H(y).
        """
        return self.propagator(law, p).diagnostics(y)[0]

    def energy_mass(self, x0, z, tof) -> float:
        """The final mass of the energy solution z: the energy control flown with the mass
        equation m' = -m |a_c| / c ("energy_mass" law).

        Parameters
        ----------
        x0, tof
            As in residual.
        z : array (6,)
            lambda(t0) of the energy solution flown.

        Returns
        -------
        float
            m_f in m0 units (NaN if the propagation failed).
        """
        pr = self.propagate(x0, z, tof, "energy_mass")
        return float(pr.y[6]) if pr.ok else float("nan")

    def result(self, x0, xf, tof, z, law, p=1.0, stages=None) -> LegResult:
        """The LegResult of z (propagated once more), converged when |F| < 1e-10.

        Parameters
        ----------
        x0, xf, tof, z, law, p
            As in residual.
        stages : list, optional
            The route's stage log to attach.

        Returns
        -------
        LegResult
            The leg at z.
        """
        F, pr = self.residual(x0, xf, tof, z, law, p)
        nF = float(np.linalg.norm(F))
        ok = bool(pr.ok and nF < 1e-10)
        hf = self.hamiltonian(pr.y, law, p) if pr.ok else float("nan")
        return LegResult(ok, law, np.asarray(z, float), float(pr.y[6]), nF,
                         list(pr.switch_times), pr.initial_throttle, pr.y, hf,
                         p if law.startswith("fuel_") else None, list(stages or []))

    # -- route stages ---------------------------------------------------------------------------
    def act_samples(self, x0, n, opts: CR3BPRouteOptions, origin=(0.0, 0.0, 0.0), seed=None):
        """n energy starts drawn uniformly in the ACT box of opts (eq. 43, act.py).

        Parameters
        ----------
        x0 : array (6,) or (7,)
            As in residual.
        n : int
            Number of samples.
        opts : CR3BPRouteOptions
            act_lower, act_upper and the default seed.
        origin : tuple of 3 float, optional
            The ACT frame's origin (the barycentre; the Earth for geocentric departures).
        seed : int, optional
            Overrides opts.seed.

        Returns
        -------
        list of array (6,)
            [lambda_r, lambda_v] at t0, internal units.
        """
        rng = np.random.default_rng(opts.seed if seed is None else seed)
        lo, hi = np.asarray(opts.act_lower, float), np.asarray(opts.act_upper, float)
        out = []
        for _ in range(n):
            a = lo + rng.random(6) * (hi - lo)
            out.append(act_to_costates(a, x0, self.mu, origin))
        return out

    def energy_solutions(self, x0, xf, tof, opts: CR3BPRouteOptions, origin=(0.0, 0.0, 0.0),
                         extra_starts=(), seed=None, max_solutions=None, max_nfev=40):
        """Distinct converged energy solutions [(m_f energy, z6)], best first (stops after
        max_solutions distinct ones if given).

        Tried from extra_starts, then zero costates, then opts.energy_starts ACT samples.

        Parameters
        ----------
        x0, xf, tof
            As in residual.
        opts : CR3BPRouteOptions
            The ACT box, sample count and seed.
        origin : tuple of 3 float, optional
            The ACT frame's origin.
        extra_starts : iterable of array (6,), optional
            Starts tried first (e.g. a neighbour's energy costates).
        seed : int, optional
            Seed of the ACT samples (default opts.seed).
        max_solutions : int, optional
            Stop after this many distinct solutions.
        max_nfev : int, optional
            hybr's F evaluations per start.

        Returns
        -------
        list of (float, array (6,))
            (energy-optimal m_f [m0 units], lambda(t0)), highest m_f first.
        """
        starts = list(extra_starts) + [np.zeros(6)] + self.act_samples(
            x0, opts.energy_starts, opts, origin, seed)
        sols = []
        for z0 in starts:
            if max_solutions and len(sols) >= max_solutions:
                break
            z, nF, ok, _ = self.newton(x0, xf, tof, z0, "energy", max_nfev=max_nfev)
            if not ok:
                continue
            if any(np.linalg.norm(z - s[1]) < 1e-6 * (1 + np.linalg.norm(z)) for s in sols):
                continue
            sols.append((self.energy_mass(x0, z, tof), z))
        sols.sort(key=lambda s: -s[0])
        return sols

    def fuel_from_energy(self, x0, xf, tof, z_energy, opts: CR3BPRouteOptions):
        """Converged fuel_exp solution at p = 1 from an energy solution, or None.

        Parameters
        ----------
        x0, xf, tof
            As in residual.
        z_energy : array (6,)
            The energy solution's lambda(t0).
        opts : CR3BPRouteOptions
            The fuel starts' lambda_m0 values, scale factors and tries.

        Returns
        -------
        array (7,) or None
            lambda(t0) of the fuel_exp solution at p = 1.
        """
        r = self.fuel_start(x0, xf, tof, z_energy, opts)
        return None if r is None else r.z

    def fuel_start(self, x0, xf, tof, z_energy, opts: CR3BPRouteOptions):
        """fuel_from_energy's converged Newton solve (z, |F|, propagation at z), or None.

        Parameters
        ----------
        x0, xf, tof, z_energy, opts
            As in fuel_from_energy.

        Returns
        -------
        object or None
            The first converged solve (with .z, .residual_norm, .converged, .propagation).
        """
        def norm(z):
            F, pr = self.residual(x0, xf, tof, z, "fuel_exp", 1.0)
            return smoothing.ranked_norm(F, pr.ok)

        starts = smoothing.fuel_starts(
            lambda k, lm0: self.fuel_guess(x0, tof, z_energy, k, lm0), norm,
            opts.lambda_m0_values, opts.scale_factors, self.c, self.T)
        return smoothing.first_converged(
            starts, lambda z0: _Solved(*self.newton(x0, xf, tof, z0, "fuel_exp", 1.0)),
            opts.newton_tries)

    def continuation(self, x0, xf, tof, z, p0, opts: CR3BPRouteOptions, stages=None, done=None):
        """Smoothing continuation p0 -> p_max (p0 2^k, shooting/smoothing); returns
        (z, p_reached). done(z, p): see smoothing.continue_smoothing; the steps: walk_steps.

        Parameters
        ----------
        x0, xf, tof
            As in residual.
        z : array (7,)
            The fuel_exp solution at p0.
        p0 : float
            Its smoothing parameter (eq. 30).
        opts : CR3BPRouteOptions
            p_max, min_step_ratio, regrow, hybr_below, max_jump.
        stages : list, optional
            Gets ("smooth", p, True, m_f, wall_s) per converged step.
        done : callable, optional
            done(z, p) -> bool at each reached target.

        Returns
        -------
        z : array (7,)
            The solution at the highest p reached.
        p : float
            That p.
        """
        step, on_step = self.walk_steps(x0, xf, tof, z, p0, opts, stages)
        return smoothing.continue_smoothing(step, z, p0, smoothing.doubling(p0, opts.p_max),
                                            opts.min_step_ratio, on_step, done, opts.regrow)

    def walk_steps(self, x0, xf, tof, z, p0, opts: CR3BPRouteOptions, stages=None):
        """(step, on_step) of the smoothing walk from (z, p0) for smoothing.continue_smoothing.

        Each step is damped Newton from the last solution; MINPACK hybrj follows a failed one
        only on a step shorter than opts.hybr_below (otherwise the step is refined first: a
        failed hybr costs about four damped Newton solves). A converged step whose |d m_f /
        d ln p| exceeds opts.max_jump times the previous step's is refused as a jump to
        another extremal (refined like a failed step): one L1 -> L2 candidate's family jumps
        from 997.03 to 993.79 kg between p = 27.5 and 30.8 with longer steps.

        Parameters
        ----------
        x0, xf, tof, z, stages
            As in continuation.
        p0 : float or None
            z's smoothing parameter (None: z solves none).
        opts : CR3BPRouteOptions
            hybr_below, max_jump.

        Returns
        -------
        step : callable
            step(z, p) -> (converged, z_new, info).
        on_step : callable
            on_step(p, info) after each converged step.
        """
        hist = []                    # (ln p, m_f) of the accepted steps

        def step(z, p):
            t = time.perf_counter()
            z1, nF, ok, pr = self.newton(x0, xf, tof, z, "fuel_exp", p, method="newton")
            if not ok and (not hist or p / math.exp(hist[-1][0]) < opts.hybr_below):
                z1, nF, ok, pr = self.newton(x0, xf, tof, z, "fuel_exp", p)
            if ok and smoothing.jumped(hist, math.log(p), float(pr.y[6]), opts.max_jump):
                ok = False
            return ok, z1, (pr, t)

        def on_step(p, info):
            pr, t = info
            hist.append((math.log(p), float(pr.y[6])))
            if stages is not None:
                stages.append(("smooth", p, True, float(pr.y[6]), time.perf_counter() - t))

        if p0 is not None:
            hist.append((math.log(p0), float(self.propagate(x0, z, tof, "fuel_exp", p0).y[6])))
        return step, on_step

    def to_bang_bang(self, x0, xf, tof, z, p0, opts: CR3BPRouteOptions, stages=None):
        """Continuation from (z, p0) to the exact bang-bang solution: (bang-bang LegResult,
        the smoothed z it was solved from, that z's p).

        At every target p >= opts.bang_bang_from the bang-bang Newton is tried from the
        smoothed solution, and the first that converges ends the walk. That Newton costs
        about one continuation step (0.01-0.2 s on L1 -> L2), while the walk to p_max can
        cost many failed steps: one L1 -> L2 candidate needed 15 s to reach p = 431, and the
        bang-bang root it gives there is the one p = 91 already gives. When no target
        converges, bang-bang is solved from the walk's end (converged False if that fails
        too). stages gets ("bang_bang_try", p, False, nan, s) per failed try and
        ("bang_bang", None, converged, m_f, s) at the end (no p: the records' convention).

        Parameters
        ----------
        x0, xf, tof, z, p0
            As in continuation.
        opts : CR3BPRouteOptions
            p_max, bang_bang_from and the walk's settings.
        stages : list, optional
            The stage log to append to.

        Returns
        -------
        result : LegResult
            The bang-bang leg (eq. 12), converged or not.
        z : array (7,)
            The smoothed unknowns it was solved from.
        p : float
            Their p.
        """
        def attempt(zp):
            t = time.perf_counter()
            return self.bang_bang(x0, xf, tof, zp), time.perf_counter() - t

        def failed_try(p, tried):
            if stages is not None:
                stages.append(("bang_bang_try", p, False, float("nan"), tried[1]))

        step, on_step = self.walk_steps(x0, xf, tof, z, p0, opts, stages)
        (bb, wall), z, p = smoothing.walk_to_bang_bang(
            step, z, p0, smoothing.doubling(p0, opts.p_max), opts.min_step_ratio, attempt,
            on_step, opts.regrow, opts.bang_bang_from, failed_try,
            converged=lambda r: r[0].converged)
        if stages is not None:
            stages.append(("bang_bang", None, bb.converged,
                           bb.m_f if bb.converged else float("nan"), wall))
        return bb, z, p

    def bang_bang(self, x0, xf, tof, z0, max_nfev=60) -> LegResult:
        """The exact bang-bang leg (eq. 12) by Newton from z0 (damped Newton, central differences).

        Parameters
        ----------
        x0, xf, tof
            As in residual.
        z0 : array (7,)
            The start (e.g. a smoothed solution).
        max_nfev : int, optional
            Evaluation budget (newton's).

        Returns
        -------
        LegResult
            The bang-bang leg at the last iterate.
        """
        z, nF, ok, pr = self.newton(x0, xf, tof, z0, "bang_bang", max_nfev=max_nfev)
        return self.result(x0, xf, tof, z, "bang_bang")

    def solve(self, x0, xf, tof, opts: CR3BPRouteOptions = CR3BPRouteOptions(), origin=(0.0, 0.0, 0.0),
              energy_z=None) -> LegResult:
        """Full route: energy (ACT multistart) -> p = 1 -> continuation -> bang-bang.
        Tries the energy solutions in order of energy-optimal mass; returns the first
        converged bang-bang, else the best smoothed solution.

        Parameters
        ----------
        x0, xf, tof
            As in residual.
        opts : CR3BPRouteOptions, optional
            The route's settings.
        origin : tuple of 3 float, optional
            As in act_samples.
        energy_z : array (6,), optional
            An energy solution to start from instead of the multistart.

        Returns
        -------
        LegResult
            The bang-bang leg, else the first smoothed one (converged False), else a failure
            (law "none"); stages holds the route's log.
        """
        stages = []
        t = time.perf_counter()
        if energy_z is not None:
            esols = [(self.energy_mass(x0, energy_z, tof), np.asarray(energy_z, float))]
        else:
            esols = self.energy_solutions(x0, xf, tof, opts, origin)
        stages.append(("energy", None, bool(esols), esols[0][0] if esols else float("nan"),
                       time.perf_counter() - t))
        best_smooth = None
        for _, ze in esols[: opts.energy_keep]:
            t = time.perf_counter()
            z1 = self.fuel_from_energy(x0, xf, tof, ze, opts)
            stages.append(("start", 1.0, z1 is not None, float("nan"), time.perf_counter() - t))
            if z1 is None:
                continue
            bb, z, p = self.to_bang_bang(x0, xf, tof, z1, 1.0, opts, stages)
            if bb.converged:
                bb.stages = stages
                return bb
            if best_smooth is None:
                best_smooth = self.result(x0, xf, tof, z, "fuel_exp", p, stages)
        if best_smooth is not None:
            return best_smooth
        return LegResult(False, "none", np.zeros(7), float("nan"), float("inf"),
                         stages=stages)
