"""Chains of Table 1 nodes for an InterplanetaryProblem: the chi vector, the fixed-chi
multiple-shooting solve, its gradient and the outer NLP (paper 001 sections 3.1, 4.2-4.4).

chi = [t0 (MJD2000), TOF of every leg (days), stay of every interior rendezvous (days),
r_p of every gravity assist (km)], in that order, with the problem's bounds. The node epochs
are t_0 = t0, t_{j+1} = t_j + stay_j + TOF_j. In the functions below, pb (an
InterplanetaryProblem) is the chain and chi (array (n,)) its parametric vector, in chi_names
order.

Gradient of m_f with respect to chi. Costates give it without extra solves for departure,
free-point, flyby and rendezvous nodes (J = m0 - m_f in kg, H in kg/s, x^-/x^+ the two sides):
  departure       dJ/dt_0 = -H^+ + lambda^+.[v_b; a_b]
  free point      dJ/dt_j =  H^- - H^+                                  (= 0 at a solution)
  flyby           dJ/dt_j =  H^- - H^+ + (lambda_r^+ - lambda_r^-).v_b
  rendezvous      dJ/dt_j =  H^- - lambda^-.[v_b; a_b](t_j) - H^+ + lambda^+.[v_b; a_b](t_j + s)
                  dJ/ds_j = -H^+ + lambda^+.[v_b; a_b](t_j + s)
  final           dJ/dt_N =  H^- - lambda_r^-.v_b - lambda_v^-.a_b (rendezvous; a flyby with
                  free velocity has lambda_v = 0)
with lambda_r, lambda_v taken only on the components the node fixes. A gravity assist's
epoch is differenced alone (node_epoch_fd: TOF before +h, TOF after -h, 2 warm re-solves) and
r_p by central differences; gradient(..., fd=True) differences every component, as a check.

The fixed-chi solves of the NLP run on the chain with long legs cut by free points
(segments.py, MAX_SEGMENT_DAYS) and follow one family of exact bang-bang solutions
(ChainEvaluator); resume.py restarts the NLP from a stored record.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from orbit_opt.constants import DAY_S
from orbit_opt.ephemeris import body_state
from orbit_opt.interplanetary import segments
from orbit_opt.interplanetary.chain_route import (
    ChainSolution,
    energy_chain,
    energy_mass_chain,
    solve_chain,
)
from orbit_opt.interplanetary.chain_shooting import (
    ChainNode,
    ChainProblem,
    MultiShooter,
)
from orbit_opt.interplanetary.guess import interpolate_states
from orbit_opt.interplanetary.leg_route import TwoBodyRouteOptions
from orbit_opt.interplanetary.problem import InterplanetaryProblem
from orbit_opt.shooting import family_nlp
from orbit_opt.shooting.tracking import track_line

# --- chi ----------------------------------------------------------------------------------------

def chi_names(pb: InterplanetaryProblem) -> list:
    """The names of chi's components, in chi order.

    Parameters
    ----------
    pb : InterplanetaryProblem
        The chain (module docstring).

    Returns
    -------
    list of str
        "t0_mjd2000", "tof_<k>_days" per leg, "stay_<j>_days" per interior rendezvous,
        "rp_<j>_km" per gravity assist (j: the node's index).
    """
    names = ["t0_mjd2000"] + [f"tof_{k}_days" for k in range(pb.n_legs)]
    names += [f"stay_{j}_days" for j, nd in enumerate(pb.nodes[1:-1], 1) if nd.type == "rendezvous"]
    names += [f"rp_{j}_km" for j, nd in enumerate(pb.nodes[1:-1], 1) if nd.type == "gravity_assist"]
    return names


def chi_bounds(pb: InterplanetaryProblem) -> list:
    """The problem's bounds of chi, in chi_names order (pb: module docstring).

    Returns
    -------
    list of (float, float)
        (lo, hi) per component [MJD2000, days, days, km]; a rendezvous without stay bounds
        gets (0, 0).
    """
    b = [tuple(pb.t0_bounds_mjd2000)] + [tuple(x) for x in pb.tof_bounds_days]
    b += [tuple(nd.stay_bounds_days or (0.0, 0.0)) for nd in pb.nodes[1:-1] if nd.type == "rendezvous"]
    b += [tuple(nd.rp_bounds_km) for nd in pb.nodes[1:-1] if nd.type == "gravity_assist"]
    return b


def mission_days(pb: InterplanetaryProblem, chi) -> float:
    """Launch to the last node [days]: the sum of the TOFs and stays (linear in chi; pb and
    chi as in the module docstring).

    Returns
    -------
    float
        The mission duration [d].
    """
    ep = node_epochs(pb, chi)
    return float(ep[-1][0] - ep[0][0])


def _split(pb: InterplanetaryProblem, chi):
    chi = np.asarray(chi, float)
    n = pb.n_legs
    t0, tofs = chi[0], chi[1:1 + n]
    rest = list(chi[1 + n:])
    stays, rps = {}, {}
    for j, nd in enumerate(pb.nodes[1:-1], 1):
        if nd.type == "rendezvous":
            stays[j] = rest.pop(0)
    for j, nd in enumerate(pb.nodes[1:-1], 1):
        if nd.type == "gravity_assist":
            rps[j] = rest.pop(0)
    return t0, tofs, stays, rps


def node_epochs(pb: InterplanetaryProblem, chi) -> list:
    """(t_arrival, t_leave) MJD2000 of every node of pb at chi (module docstring).

    Returns
    -------
    list of (float, float)
        Per node, arrival and departure epoch [MJD2000]; they differ only at a rendezvous
        with a stay.
    """
    t0, tofs, stays, _ = _split(pb, chi)
    out, t = [], t0
    for j in range(len(pb.nodes)):
        s = stays.get(j, 0.0)
        out.append((t, t + s))
        if j < pb.n_legs:
            t = t + s + tofs[j]
    return out


def chain_problem(pb: InterplanetaryProblem, chi) -> ChainProblem:
    """The fixed-chi multiple-shooting problem of pb at chi (module docstring; node epochs
    in seconds from MJD2000 0).

    Returns
    -------
    ChainProblem
        Nodes with body states from the ephemeris [km, km/s] (also after a stay), the
        departure v_inf, gravity-assist r_p [km] and GM, and the spacecraft; a final
        "arrival" node becomes a rendezvous.
    """
    _, _, stays, rps = _split(pb, chi)
    ep = node_epochs(pb, chi)
    nodes = []
    for j, nd in enumerate(pb.nodes):
        ta, tl = ep[j]
        typ = nd.type
        if j == len(pb.nodes) - 1 and typ == "arrival":
            typ = "rendezvous"
        kw = {}
        if nd.type != "free_point":
            r, v, _ = body_state(nd.body, ta)
            kw.update(r_km=tuple(r), v_km_s=tuple(v))
            if stays.get(j, 0.0) > 0:
                ro, vo, _ = body_state(nd.body, tl)
                kw.update(stay_s=stays[j] * DAY_S, r_out_km=tuple(ro), v_out_km_s=tuple(vo))
        if j == 0:
            kw.update(vinf_km_s=nd.vinf_km_s, vinf_direction=nd.vinf_direction)
        elif j == len(pb.nodes) - 1 and nd.type == "flyby":
            kw.update(vinf_km_s=nd.vinf_km_s)
        if nd.type == "gravity_assist":
            kw.update(mu_body_km3_s2=nd.mu_body, rp_km=rps[j])
        nodes.append(ChainNode(typ, ta * DAY_S, label=nd.body or "", **kw))
    sc = pb.spacecraft
    return ChainProblem(tuple(nodes), sc.m0_kg, sc.thrust_n, sc.isp_s, pb.mu_sun_km3_s2,
                        sc.g0_m_s2, tol=pb.integration_tol)


def free_point_guesses(pb: InterplanetaryProblem, cp: ChainProblem,
                       revolutions: int | None = None) -> list:
    """Element-interpolation guesses (internal units) at free points, between the bracketing
    body nodes (guess.py).

    Parameters
    ----------
    pb : InterplanetaryProblem
        The chain (module docstring).
    cp : ChainProblem
        Its fixed-chi problem (chain_problem).
    revolutions : int, optional
        Revolutions of the interpolation (None: guess.py's default).

    Returns
    -------
    list of dict or None
        Per node of cp, {"r": position [L], "v": velocity [L/TU]} at a free point, None
        elsewhere.
    """
    sc = cp.scaling
    out = [None] * len(cp.nodes)
    body_idx = [j for j, nd in enumerate(cp.nodes) if nd.type != "free_point"]
    for a, b in zip(body_idx[:-1], body_idx[1:]):
        if b - a < 2:
            continue
        na, nb = cp.nodes[a], cp.nodes[b]
        ra = na.r_out_km if na.r_out_km is not None else na.r_km
        va = na.v_out_km_s if na.v_out_km_s is not None else na.v_km_s
        if a == 0 and na.vinf_km_s:
            va = np.asarray(va) * (1.0 + na.vinf_km_s / np.linalg.norm(va))
        times = [cp.nodes[j].t_s for j in range(a + 1, b)]
        sts, _ = interpolate_states(ra, va, cp.leg_start_s(a), nb.r_km, nb.v_km_s, nb.t_s,
                                    times, cp.mu_km3_s2, revolutions)
        for j, (r, v) in zip(range(a + 1, b), sts):
            out[j] = {"r": np.asarray(r) / sc.length_km, "v": np.asarray(v) / sc.vu_km_s}
    return out


def solve_at(pb: InterplanetaryProblem, chi, opts: TwoBodyRouteOptions = TwoBodyRouteOptions(),
             energy_init: str | None = None, revolutions: int | None = None, **kw) -> ChainSolution:
    """The full route at fixed chi. energy_init default: target homotopy for departure ->
    free points -> final chains (multi-revolution safe), leg-wise otherwise.

    Parameters
    ----------
    pb, chi
        The chain and the point (module docstring).
    opts : TwoBodyRouteOptions, optional
        The route's settings (smoothing law, p_max, starts).
    energy_init : str, optional
        "target_homotopy" or "legwise" (free-point guesses from free_point_guesses).
    revolutions : int, optional
        Revolutions of the guesses.
    **kw
        More keywords of chain_route.solve_chain.

    Returns
    -------
    ChainSolution
        The bang-bang solution if it converged, else the best smoothed one (converged tells).
    """
    cp = chain_problem(pb, chi)
    energy_init, guesses = _energy_start(pb, cp, energy_init, revolutions)
    return solve_chain(cp, guesses, opts, energy_init=energy_init, revolutions=revolutions, **kw)


def _energy_start(pb: InterplanetaryProblem, cp: ChainProblem, energy_init, revolutions):
    if energy_init is None:
        only_fp = all(nd.type == "free_point" for nd in pb.nodes[1:-1]) and pb.n_legs > 1
        energy_init = "target_homotopy" if only_fp else "legwise"
    guesses = free_point_guesses(pb, cp, revolutions) if energy_init == "legwise" else None
    return energy_init, guesses


def energy_m_f_at(pb: InterplanetaryProblem, chi, ftol: float | None = None) -> float:
    """The energy-optimal chain's final mass at chi [kg] (solve_at's first stage alone, the
    global stage's row model); NaN where it does not converge.

    Parameters
    ----------
    pb, chi
        The chain and the point (module docstring).
    ftol : float, optional
        Newton's tolerance (default: the route's, TwoBodyRouteOptions().ftol).

    Returns
    -------
    float
        m_f [kg] by the rocket equation along the energy-optimal control, or NaN.
    """
    ftol = TwoBodyRouteOptions().ftol if ftol is None else ftol
    cp = chain_problem(pb, chi)
    energy_init, guesses = _energy_start(pb, cp, None, None)
    _, e = energy_chain(cp, guesses, ftol, energy_init=energy_init)
    return float(energy_mass_chain(cp, e.z)[-1] * cp.m0_kg) if e.converged else math.nan


# --- gradient ----------------------------------------------------------------------------------

def costate_time_gradient(pb: InterplanetaryProblem, chi, sol: ChainSolution,
                          node_dJ_dt: dict | None = None) -> np.ndarray:
    """dm_f/dchi [kg per chi unit] from the costates; NaN for gravity-assist components
    unless node_dJ_dt gives dJ/dt_j [kg/s] of those nodes' epochs (node_epoch_fd).

    The node formulas are those of the module docstring, chained through t_j = t0 + sum_{k<j}
    (stay_k + TOF_k); r_p components are always NaN (differenced by gradient()).

    Parameters
    ----------
    pb, chi
        The chain and the point of sol (module docstring).
    sol : ChainSolution
        A converged solution at chi (its legs' costates and Hamiltonians, in kg and kg/s).
    node_dJ_dt : dict, optional
        Node index -> dJ/dt_j [kg/s] for gravity-assist epochs.

    Returns
    -------
    array (n,)
        dm_f/dchi [kg/day for epochs, TOFs and stays; NaN for r_p and unknown nodes].
    """
    cp = chain_problem(pb, chi)
    N = cp.n_legs
    ep = node_epochs(pb, chi)
    dJ_dt = np.zeros(N + 1)          # per node arrival epoch [kg/s]
    dJ_ds = {}
    legs = sol.legs
    nan_nodes = set()
    for j, nd in enumerate(pb.nodes):
        typ = cp.nodes[j].type
        if j > 0:
            lf, xf, hm = legs[j - 1]["lambda_f"], legs[j - 1]["xf"], legs[j - 1]["hf_kg_s"]
        if j < N:
            l0, hp = legs[j]["lambda0"], legs[j]["h0_kg_s"]
        if j == 0:
            _, vb, ab = body_state(nd.body, ep[0][0])
            dJ_dt[0] = -hp + l0[0:3] @ vb + l0[3:6] @ ab
        elif j == N:
            _, vb, ab = body_state(nd.body, ep[j][0])
            g = hm - lf[0:3] @ vb
            if typ == "rendezvous" or cp.nodes[j].vinf_km_s == 0:
                g -= lf[3:6] @ ab
            elif cp.nodes[j].vinf_km_s is not None:
                g = math.nan           # final flyby with |v_inf| given: not derived here
            dJ_dt[j] = g
        elif typ == "free_point":
            dJ_dt[j] = hm - hp
        elif typ == "flyby":
            _, vb, _ = body_state(nd.body, ep[j][0])
            dJ_dt[j] = hm - hp + (l0[0:3] - lf[0:3]) @ vb
        elif typ == "rendezvous":
            _, vb, ab = body_state(nd.body, ep[j][0])
            _, vo, ao = body_state(nd.body, ep[j][1])
            out = -hp + l0[0:3] @ vo + l0[3:6] @ ao
            dJ_dt[j] = hm - lf[0:3] @ vb - lf[3:6] @ ab + out
            dJ_ds[j] = out
        elif node_dJ_dt and j in node_dJ_dt:
            dJ_dt[j] = node_dJ_dt[j]
        else:
            nan_nodes.add(j)
            dJ_dt[j] = math.nan
    # chain rule: t_j = t0 + sum_{k<j} (stay_k + tof_k)
    names = chi_names(pb)
    g = np.zeros(len(names))
    g[0] = dJ_dt.sum()
    for k in range(N):
        g[1 + k] = dJ_dt[k + 1:].sum()
    i = 1 + N
    for j, nd in enumerate(pb.nodes[1:-1], 1):
        if nd.type == "rendezvous":
            g[i] = dJ_ds[j] + dJ_dt[j + 1:].sum()
            i += 1
    for j, nd in enumerate(pb.nodes[1:-1], 1):
        if nd.type == "gravity_assist":
            g[i] = math.nan
            i += 1
    g = -g * DAY_S                   # dm_f/dchi per day
    for k, n in enumerate(names):
        if n.startswith("rp_"):
            g[k] = math.nan          # per km, from finite differences
    return g


DIRECTION_WALK_HALVINGS = 4   # direction_check's retry: rotation steps down to angle / 16


def direction_check(pb: InterplanetaryProblem, chi, sol: ChainSolution, angle: float = 0.005,
                    opts: TwoBodyRouteOptions = TwoBodyRouteOptions()) -> list:
    """m_f with the departure v_inf direction frozen at u rotated by +-angle [rad] about two
    axes normal to u (warm-started re-solves): all below sol.m_f_kg means the transversality
    direction found is a local maximum over the sphere (second-order check).

    A rotated solve from sol's unknowns that does not converge is retried by walking the
    rotation from 0 to angle (_rotation_walk); NaN only for a rotation that walk does not
    reach either. (Earth-Apophis-Earth at the paper's chi, measured on an AVX2 host: one
    5 mrad rotation starts at |F| = 6.3e-3, hybr's first step overshoots to |F| = 0.16 where
    leg 0's 0.15 TU thrust arc vanishes, and hybr (60) + LM (30 iterations) end at
    |F| = 4.5e-6; a restart from that point converges in 44 evaluations.)

    Parameters
    ----------
    pb, chi
        As in `costate_time_gradient`.
    sol : ChainSolution
        A converged bang-bang solution at chi.
    angle : float, optional
        The rotation [rad] (default 5 mrad).
    opts : TwoBodyRouteOptions, optional
        Not used.

    Returns
    -------
    list of float
        Four m_f [kg] (+angle, -angle about each axis); NaN where no solve converged.

    Raises
    ------
    ValueError
        When sol is not a bang-bang solution.
    """
    if sol.law != "bang_bang":
        raise ValueError("direction_check needs a bang-bang solution")
    cp = chain_problem(pb, chi)
    if sol.node_index is not None:        # z belongs to the chain with free-point cuts
        cp = segments.segmented(cp, np.diff(sol.node_index))[0]
    vrel = sol.legs[0]["x0"][3:6] - np.asarray(cp.nodes[0].v_km_s)
    u = vrel / np.linalg.norm(vrel)
    a = np.cross(u, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    b = np.cross(u, a)

    def shooter(axis, sgn, ang):
        ud = math.cos(ang) * u + math.sin(sgn * ang) * axis
        cpd = replace(cp, nodes=(replace(cp.nodes[0], vinf_direction=tuple(ud)),)
                       + cp.nodes[1:])
        return MultiShooter(cpd, sol.law)

    out = []
    for axis in (a, b):
        for sgn in (1.0, -1.0):
            ms0 = MultiShooter(cp, sol.law)
            msd = shooter(axis, sgn, angle)
            vals = ms0.unpack(sol.z)
            y0 = ms0.start_state(0, sol.z)
            vals[0] = msd.departure_block(y0[7:10], y0[10:13], y0[13])
            z0 = msd.pack(vals)
            r = msd.solve(z0)
            if not r.converged:
                m_f = _rotation_walk(lambda ang: shooter(axis, sgn, ang), z0, angle, r.z)
            else:
                m_f = msd.m_f(r)
            out.append(m_f)
    return out


def _rotation_walk(shooter, z0, angle: float, z_failed) -> float:
    """m_f [kg] at the rotation `angle` after the direct solve from z0 (sol's unknowns, the
    solution at rotation 0) failed and stopped at z_failed: every solve is hybr + LM
    (MultiShooter.solve) and, if that does not converge, once more from its last iterate
    (a fresh Jacobian and trust region); first at `angle` from z_failed, then walking the
    angle from 0 (shooting.tracking.track_line, steps halved down to
    2^-DIRECTION_WALK_HALVINGS of it), each step warm-started from the last converged one.
    NaN if the walk does not reach `angle`."""
    def solve(ms, z):
        r = ms.solve(z)
        if not r.converged:
            r = ms.solve(r.z)
        return r

    ms = shooter(angle)
    r = solve(ms, z_failed)
    if r.converged:
        return ms.m_f(r)

    def step(c, prev):
        ms = shooter(float(c[0]))
        r = solve(ms, prev[0])
        return (r.z, ms.m_f(r)) if r.converged else None

    t = track_line(np.zeros(1), (np.asarray(z0, float), math.nan), np.array([angle]), step,
                   halvings=DIRECTION_WALK_HALVINGS)
    return t.state[1] if t.reached else math.nan


MAX_SEGMENT_DAYS = 200.0    # segments.py: legs cut into pieces of at most this [days]


def segment_counts(pb: InterplanetaryProblem, max_segment_days: float | None = MAX_SEGMENT_DAYS):
    """Segments per leg from the TOF upper bounds (fixed for the problem: warm starts keep
    their layout over chi).

    Parameters
    ----------
    pb : InterplanetaryProblem
        The chain (module docstring); its TOF upper bounds set the counts.
    max_segment_days : float or None, optional
        Longest segment [days]; None: one segment per leg.

    Returns
    -------
    tuple of int
        Segments per leg (segments.segment_counts).
    """
    return segments.segment_counts([b[1] for b in pb.tof_bounds_days], max_segment_days)


def segmented_chain(pb: InterplanetaryProblem, chi, counts) -> tuple:
    """(segmented ChainProblem at chi, positions of pb's nodes in it).

    Parameters
    ----------
    pb, chi
        The chain and the point (module docstring), as in `chain_problem`.
    counts : tuple of int
        Segments per leg (segment_counts).

    Returns
    -------
    cp : ChainProblem
        The chain with long legs cut by free points.
    index : tuple of int
        Where each of pb's nodes sits in cp.
    """
    return segments.segmented(chain_problem(pb, chi), counts)


class ChainEvaluator:
    """m_f(chi) on one family of exact bang-bang solutions, tracked along the way.

    The first solve (or any with warm=False) runs the full route (solve_at) and lifts its
    bang-bang solution onto the segmented chain (long legs cut by free points, segments.py);
    every later one starts the exact bang-bang Newton from the last accepted solution's
    unknowns and walks there from last_chi (_track: adaptive steps, down to 2^-path_steps
    of the way).
    A point the tracking does not reach is reported as not converged (cold_restart=False):
    a restart from scratch there may land on another extremal (GTOC3: 33 kg worse), which
    the NLP would then follow. max_segment_days None: no cuts (the chain as given).

    Parameters
    ----------
    pb : InterplanetaryProblem
        The chain (module docstring).
    opts : TwoBodyRouteOptions, optional
        The route's settings.
    revolutions : int, optional
        Revolutions of the cold route's guesses.
    path_steps : int, optional
        Halvings of a tracked step before the point counts as failed.
    max_segment_days : float or None, optional
        Longest segment [days] of the segmented chain (default MAX_SEGMENT_DAYS).
    cold_restart : bool, optional
        Run the full route where the tracking fails.
    """

    def __init__(self, pb: InterplanetaryProblem, opts: TwoBodyRouteOptions = TwoBodyRouteOptions(),
                 revolutions: int | None = None, path_steps: int = 4,
                 max_segment_days: float | None = MAX_SEGMENT_DAYS, cold_restart: bool = False):
        self.pb, self.opts, self.revolutions = pb, opts, revolutions
        self.last: ChainSolution | None = None
        self.last_chi: np.ndarray | None = None     # chi of self.last (None: unknown)
        self.path_steps = path_steps
        self.counts = segment_counts(pb, max_segment_days)
        self.cold_restart = cold_restart
        self.deadline: float | None = None   # time.perf_counter() after which no warm step
        self.evaluations = 0
        self.history = []

    def _chain(self, chi):
        return segmented_chain(self.pb, chi, self.counts)

    def _warm(self, chi, z0):
        # exact bang-bang from the last point's unknowns alone: a retry through the smoothed
        # law at p_max rescued 0 of 73 failed steps on GTOC3 and 2 of 11 on Earth-Venus (whose
        # NLP then ends at the same m_f without it), and cost 63 % of GTOC3's NLP time
        cp, index = self._chain(chi)
        s = solve_chain(cp, None, self.opts, fuel_z0=z0)
        return segments.merged(s, index) if s.converged and s.law == "bang_bang" else None

    def lift(self, chi, sol: ChainSolution) -> ChainSolution | None:
        """A bang-bang solution of the chain as given (solve_at) -> the same solution on the
        segmented chain (propagated cut states, one Newton check); None if that fails.

        Parameters
        ----------
        chi : array (n,)
            The point of sol (module docstring).
        sol : ChainSolution
            A converged bang-bang solution of the unsegmented (or already segmented) chain.

        Returns
        -------
        ChainSolution or None
            The solution on the segmented chain (sol itself if already on this layout).
        """
        if sol.node_index is not None:
            return sol if tuple(np.diff(sol.node_index)) == self.counts else None
        cp = chain_problem(self.pb, chi)
        cps, index = self._chain(chi)
        z = segments.lift(cp, sol.z, "bang_bang", cps, index)
        s = solve_chain(cps, None, self.opts, fuel_z0=z)
        if not (s.converged and s.law == "bang_bang"):
            return None
        return replace(segments.merged(s, index), stages=sol.stages, energy_z=sol.energy_z,
                       energy_m_f_kg=sol.energy_m_f_kg, p_max=sol.p_max)

    def _cold(self, chi) -> ChainSolution:
        sol = solve_at(self.pb, chi, self.opts, revolutions=self.revolutions)
        if not (sol.converged and sol.law == "bang_bang"):
            return sol
        return self.lift(chi, sol) or sol

    def _track(self, chi, halvings):
        """From (last_chi, last) to chi along the straight line in chi, each point a warm
        exact bang-bang solve from the previous one (shooting.tracking.track_line, steps a
        fraction of the whole way): the step doubles after a success and halves after a
        failure, down to 2^-halvings of the whole way (then None); None also once
        self.deadline has passed."""
        t = track_line(self.last_chi, self.last, chi, lambda c, prev: self._warm(c, prev.z),
                       halvings=halvings, step_of="whole", deadline=self.deadline)
        if not t.reached:
            return None
        self.last, self.last_chi = t.state, t.chi
        return self.last

    def _trackable(self) -> bool:
        return (self.last is not None and self.last.converged and self.last.law == "bang_bang"
                and self.last.node_index is not None
                and tuple(np.diff(self.last.node_index)) == self.counts)

    def solve(self, chi, warm: bool = True) -> ChainSolution:
        """The exact bang-bang solution at chi: tracked from the last accepted point when warm,
        else (or after a failed tracking with cold_restart) the full route.

        Parameters
        ----------
        chi : array (n,)
            The point to solve at (module docstring).
        warm : bool, optional
            Track from the last accepted solution when there is one.

        Returns
        -------
        ChainSolution
            Converged or not (m_f_kg NaN when the tracking lost the family); a converged
            bang-bang one becomes the new tracking start.
        """
        self.evaluations += 1
        chi = np.asarray(chi, float)
        sol = None
        if warm and self.last is not None and self.last.node_index is None \
                and self.last_chi is not None and self.last.converged \
                and self.last.law == "bang_bang":
            self.last = self.lift(self.last_chi, self.last) or self.last
        tracked = warm and self._trackable()
        if tracked:
            keep = (self.last, self.last_chi)
            sol = self._track(chi, self.path_steps)
            if sol is None:
                self.last, self.last_chi = keep
        if sol is None and (not tracked or self.cold_restart):
            sol = self._cold(chi)
        if sol is None:          # tracking lost the family: not a point of it
            sol = replace(self.last, converged=False, m_f_kg=math.nan, stages=[])
        if sol.converged and sol.law == "bang_bang":
            self.last, self.last_chi = sol, chi.copy()
        self.history.append((chi.copy(), sol.m_f_kg, sol.converged))
        return sol


def node_epoch_fd(pb: InterplanetaryProblem, chi, sol: ChainSolution, ev: ChainEvaluator,
                  j: int, h_days: float = 0.01) -> float:
    """dJ/dt_j [kg/s] of node j's epoch alone (TOF_{j-1} + h, TOF_j - h: the other nodes
    stay), central differences of warm re-solves from sol; J = m0 - m_f.

    Parameters
    ----------
    pb, chi
        As in `costate_time_gradient`.
    sol : ChainSolution
        The converged solution at chi (the re-solves start from it).
    ev : ChainEvaluator
        The evaluator that re-solves (its tracking start is restored afterwards).
    j : int
        The node index (interior).
    h_days : float, optional
        The difference step [d].

    Returns
    -------
    float
        dJ/dt_j [kg/s] (one-sided if one side fails, NaN if both do).
    """
    vals = []
    for sgn in (1.0, -1.0):
        c = np.array(chi, float)
        c[1 + j - 1] += sgn * h_days
        c[1 + j] -= sgn * h_days
        ev.last, ev.last_chi = sol, np.array(chi, float)
        vals.append(ev.solve(c).m_f_kg)
    ev.last, ev.last_chi = sol, np.array(chi, float)
    return -_difference(vals, sol.m_f_kg, h_days) / DAY_S


def _difference(vals, centre, h):
    """Central difference of (f(+h), f(-h)); one-sided from the centre value when one side
    did not converge (NaN; e.g. a switching-structure change the exact Newton does not
    cross lies within h); NaN if neither did."""
    up, down = vals
    if math.isfinite(up) and math.isfinite(down):
        return (up - down) / (2.0 * h)
    if math.isfinite(up):
        return (up - centre) / h
    if math.isfinite(down):
        return (centre - down) / h
    return math.nan


def gradient(pb: InterplanetaryProblem, chi, sol: ChainSolution, ev: ChainEvaluator,
             fd: bool = False, h_days: float = 0.01, h_km: float = 10.0,
             needed=None) -> np.ndarray:
    """dm_f/dchi: costates where available, a gravity assist's epoch by node_epoch_fd (2
    solves each), central differences of chi for the rest (r_p), or all of it with fd.

    Parameters
    ----------
    pb, chi, sol
        As in `costate_time_gradient`.
    ev : ChainEvaluator
        The evaluator for the re-solves.
    fd : bool, optional
        Central differences for every component (a check of the costate formulas).
    h_days : float, optional
        Difference step of epochs, TOFs and stays [d].
    h_km : float, optional
        Difference step of r_p [km].
    needed : array (n,) of bool, optional
        Components wanted (None: all); the others are 0 and cost no re-solve.

    Returns
    -------
    array (n,)
        dm_f/dchi [kg/day for epochs, TOFs and stays, kg/km for r_p].
    """
    if sol.node_index is None and sol.converged and sol.law == "bang_bang":
        sol = ev.lift(chi, sol) or sol      # once: every re-solve starts from it
    steps, ev.path_steps = ev.path_steps, min(ev.path_steps, FD_PATH_STEPS)
    try:
        return _gradient(pb, chi, sol, ev, fd, h_days, h_km, needed)
    finally:
        ev.path_steps = steps


FD_PATH_STEPS = 1    # a difference step the warm Newton misses is not reached by halving it
                     # to 1/16 either (GTOC3: 100 s per failed side with 4 halvings)


def _node_dependents(pb: InterplanetaryProblem, j: int) -> np.ndarray:
    """Which chi components move node j's epoch (t0, TOFs and stays before it)."""
    n = pb.n_legs
    m = np.zeros(len(chi_names(pb)), bool)
    m[0] = True
    m[1:1 + j] = True
    i = 1 + n
    for jj, nd in enumerate(pb.nodes[1:-1], 1):
        if nd.type == "rendezvous":
            m[i] = jj < j
            i += 1
    return m


def _gradient(pb, chi, sol, ev, fd, h_days, h_km, needed=None):
    """needed: bool mask of the components wanted (None: all); the others are 0 and no
    re-solve is spent on them (a gravity assist's epoch only if a wanted one moves it)."""
    need = np.ones(len(chi), bool) if needed is None else np.asarray(needed, bool)
    if fd:
        g = np.full(len(chi), np.nan)
    else:
        ga = {j: node_epoch_fd(pb, chi, sol, ev, j, h_days)
              for j, nd in enumerate(pb.nodes[1:-1], 1)
              if nd.type == "gravity_assist" and np.any(need & _node_dependents(pb, j))}
        g = costate_time_gradient(pb, chi, sol, ga)
    g = np.where(need, g, 0.0)
    names = chi_names(pb)
    for k in np.nonzero(~np.isfinite(g))[0]:
        h = h_km if names[k].startswith("rp_") else h_days
        vals = []
        for sgn in (1.0, -1.0):
            c = np.array(chi, float)
            c[k] += sgn * h
            ev.last, ev.last_chi = sol, np.array(chi, float)
            vals.append(ev.solve(c).m_f_kg)
        g[k] = _difference(vals, sol.m_f_kg, h)
    ev.last, ev.last_chi = sol, np.array(chi, float)
    return g


@dataclass
class ChainOptimum:
    """The result of optimise.

    Parameters
    ----------
    chi : array (n,)
        The point returned (module docstring).
    m_f_kg : float
        Its final mass [kg].
    gradient : array (n,)
        Its dm_f/dchi [kg per chi unit].
    solution : ChainSolution
        Its solution.
    nit : int
        SLSQP iterations (-1: stopped early, see message).
    evaluations : int
        The evaluator's solves so far.
    wall_s : float
        Wall time [s].
    message : str
        SLSQP's message, or why the NLP stopped.
    active_bounds : list of str
        chi names at a bound.
    """
    chi: np.ndarray
    m_f_kg: float
    gradient: np.ndarray
    solution: ChainSolution
    nit: int
    evaluations: int
    wall_s: float
    message: str
    active_bounds: list


RP_SCALE_KM = 1000.0     # r_p enters SLSQP in 1000 km (days stay days): comparable steps


# The NLP ended without one converged point (not even its start): the candidate fails, the
# request is not invalid (the shared driver's exception, under its old name here).
NoConvergedPoint = family_nlp.NoConvergedPoint


def optimise(pb: InterplanetaryProblem, chi0, opts: TwoBodyRouteOptions = TwoBodyRouteOptions(),
             evaluator: ChainEvaluator | None = None, maxiter: int = 40,
             fd: bool = False, max_wall_s: float | None = None,
             free: list | None = None) -> ChainOptimum:
    """SLSQP over chi within the problem's bounds, maximising m_f (shooting.family_nlp).

    Variables scaled to days and 1000 km (RP_SCALE_KM). Every point is an exact bang-bang
    solution of the evaluator's family (a point the tracking does not reach counts as
    failed: SLSQP's line search backs off). max_wall_s: when it runs out the NLP stops with
    the best converged point so far (message says so). free: names of the chi components
    the NLP may move (None: all); the others stay at chi0 (a pass over the part of chi
    whose re-solves converge, when the rest sits at a switching-structure change).

    Parameters
    ----------
    pb : InterplanetaryProblem
        The chain (its max_mission_days becomes a linear constraint).
    chi0 : array (n,)
        The start (a chi, module docstring).
    opts : TwoBodyRouteOptions, optional
        The route's settings (for a new evaluator).
    evaluator : ChainEvaluator, optional
        One that already tracks a family at chi0.
    maxiter : int, optional
        SLSQP iterations.
    fd : bool, optional
        Gradients by central differences throughout.
    max_wall_s : float, optional
        Wall-time budget [s].
    free : list of str, optional
        chi names the NLP may move.

    Returns
    -------
    ChainOptimum
        The point and how the NLP ended.

    Raises
    ------
    ValueError
        For an unknown name in free.
    NoConvergedPoint
        When the NLP stopped with no converged point at all.
    """
    ev = evaluator or ChainEvaluator(pb, opts)
    t_start = time.perf_counter()
    bounds = chi_bounds(pb)
    names = chi_names(pb)
    w_x = np.array([RP_SCALE_KM if n.startswith("rp_") else 1.0 for n in names])
    if free is not None and set(free) - set(names):
        raise ValueError(f"free: unknown chi names {sorted(set(free) - set(names))}")
    mask = np.array([free is None or n in free for n in names])

    def evaluate(x):
        s = ev.solve(x)
        grad = gradient(pb, x, s, ev, fd=fd, needed=mask) if s.converged \
            else np.zeros(len(x))
        grad = np.where(np.isfinite(grad), grad, 0.0)
        return family_nlp.Evaluation(bool(s.converged), s.m_f_kg, grad, s)

    linear = []
    if pb.max_mission_days is not None:
        # sum of TOFs and stays <= max (e.g. GTOC3's 10 years); a linear constraint
        linear.append((np.array([1.0 if n.startswith(("tof_", "stay_")) else 0.0
                                 for n in names]), pb.max_mission_days))

    def feasible(x):
        return (all(lo - 1e-9 <= v <= hi + 1e-9 for v, (lo, hi) in zip(x, bounds)) and
                (pb.max_mission_days is None or
                 mission_days(pb, x) <= pb.max_mission_days + 1e-9))

    deadline0 = ev.deadline
    if max_wall_s is not None:   # also stops the re-solves inside a point's gradient
        ev.deadline = t_start + max_wall_s
    try:
        o = family_nlp.maximise(evaluate, chi0, bounds, w_x, fixed=~mask, linear=linear,
                                maxiter=maxiter, ftol=1e-9, failed_cost=1e4,
                                max_wall_s=max_wall_s, t_start=t_start, feasible=feasible,
                                keep="final")
    finally:
        ev.deadline = deadline0
    x, s, g, nit, message = o.chi, o.payload, o.gradient, o.nit, o.message
    if o.stopped is not None:
        nit = -1
        over = max_wall_s is not None and time.perf_counter() - t_start > max_wall_s
        message = (f"stopped: wall-time budget {max_wall_s:.0f} s" if over else
                   "stopped: SLSQP ended on a point off the family") + \
            "; best converged point returned"
    if pb.max_mission_days is not None and mission_days(pb, x) > pb.max_mission_days + 1e-9:
        message += f"; mission {mission_days(pb, x):.3f} d > {pb.max_mission_days} d"
    active = [n for n, v, (lo, hi) in zip(names, x, bounds)
              if abs(v - lo) < 1e-7 * max(1.0, abs(lo)) or abs(v - hi) < 1e-7 * max(1.0, abs(hi))]
    return ChainOptimum(np.array(x), s.m_f_kg, g, s, nit, ev.evaluations,
                        time.perf_counter() - t_start, message, active)


# --- stored record ------------------------------------------------------------------------------

def solution_record(pb: InterplanetaryProblem, chi, sol: ChainSolution,
                    extra: dict | None = None) -> dict:
    """The stored-solution format of interplanetary.store (one entry per leg), for a chain.

    Parameters
    ----------
    pb, chi
        The chain and the point of sol (module docstring).
    sol : ChainSolution
        The solution.
    extra : dict, optional
        More keys, added last.

    Returns
    -------
    dict
        The record: nodes with epochs [MJD2000], legs with x0 [km, km/s, kg] and lambda0 [kg/km,
        kg s/km, -], m_f_kg, switch times [MJD2000], chi and its bounds by name, and the
        problem definition.
    """
    sc = pb.spacecraft
    cp = chain_problem(pb, chi)
    ep = node_epochs(pb, chi)
    nodes = []
    for j, nd in enumerate(pb.nodes):
        d = {"type": cp.nodes[j].type, "body": nd.body, "t_mjd2000": float(ep[j][0]),
             "vinf_km_s": None if nd.vinf_km_s is None else float(nd.vinf_km_s)}
        if ep[j][1] != ep[j][0]:
            d["t_leave_mjd2000"] = float(ep[j][1])
        if j == 0:
            vrel = sol.legs[0]["x0"][3:6] - np.asarray(cp.nodes[0].v_km_s)
            n = np.linalg.norm(vrel)
            if n > 0:
                d["vinf_direction"] = [float(x) for x in vrel / n]
        if nd.type == "gravity_assist":
            d["rp_km"] = float(cp.nodes[j].rp_km)
            d["mu_body_km3_s2"] = float(cp.nodes[j].mu_body_km3_s2)
        nodes.append(d)
    rec = {
        "problem": pb.name,
        "dynamics": "two_body_cartesian",
        "frame": "ICRF",
        "ephemeris": "de421",
        "time_scale": "TDB",
        "mu_sun_km3_s2": float(pb.mu_sun_km3_s2),
        "spacecraft": {"m0_kg": sc.m0_kg, "thrust_n": sc.thrust_n, "isp_s": sc.isp_s,
                       "g0_m_s2": sc.g0_m_s2},
        "nodes": nodes,
        "legs": [{"t0_mjd2000": float(lg["t0_s"] / DAY_S), "t1_mjd2000": float(lg["t1_s"] / DAY_S),
                  "x0": [float(x) for x in lg["x0"]], "lambda0": [float(x) for x in lg["lambda0"]],
                  "control": sol.law} for lg in sol.legs],
        "m_f_kg": float(sol.m_f_kg),
        "switch_times_mjd2000": [float(t / DAY_S) for t in sol.switch_times_s],
        "residual_norm": float(sol.residual_norm),
        "chi": {n: float(x) for n, x in zip(chi_names(pb), chi)},
        "chi_bounds": {n: [float(a), float(b)] for n, (a, b) in zip(chi_names(pb), chi_bounds(pb))},
        "problem_definition": pb.to_dict(),
    }
    if extra:
        rec.update(extra)
    return rec
