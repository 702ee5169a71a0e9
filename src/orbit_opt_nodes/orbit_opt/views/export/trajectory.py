"""A finished transfer as sampled arcs: the data both export formats write.

An arc is a stretch of one propagation at constant throttle; arcs end at every switch and at
every leg boundary (node, shooting segment, end of a spiral or a stay). Each arc is one OEM
segment: a Lagrange polynomial across a switch (a jump of the acceleration) or across a
flyby or impulse (a jump of the velocity) would smear it.

Sampling. Each arc has both ends and at least MIN_POINTS states, so every OEM segment holds
a Lagrange polynomial of INTERPOLATION_DEGREE (7). Inside an arc the step follows the local
dynamics: at most the dynamics' MAX_STEP_S and at most 1/POINTS_PER_REV of the period of a
circular orbit at the current distance from each attracting body (Earth; Sun; Earth and Moon
in the CR3BP), so a GTO perigee pass is sampled as finely as it needs and a halo is not
oversampled. The grid is equidistributed in that step (equal increments of the integral of
dt/h) and refined until it resolves h (a few passes). With `step_s` every arc is sampled
uniformly at that step instead.

Why these numbers: 8-point Lagrange interpolation at the midpoints between the samples, against
the propagation itself, is at most 4e-6 km and 4e-9 km/s on every stored solution (the GTO
spiral 1.2e-7 km with 13 335 states; 100 points per revolution would give 3e-5 km there), so
interpolating the OEM reproduces the trajectory to better than 1 cm. The one exception is
GTOC3's stays at its asteroids: 2e-3 km, the noise of the small-body ephemeris itself
(ephemeris.bodies computes t - epoch through the Julian date, ~4e-10 d ulp).
MAX_STEP_S, measured the same way with uniform steps: 60 s for paper 000's near-Earth orbits
(<= 8e-7 km; 120 s: up to 3e-4 km), 1 d for the interplanetary legs (<= 3.4e-6 km; 2 d: 9e-4
km), 1800 s for the CR3BP legs (<= 1.8e-7 km; 3600 s: 4e-5 km).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from orbit_opt.views.export.frames import ExportError, Frame, elapsed_ns

INTERPOLATION_DEGREE = 7
MIN_POINTS = INTERPOLATION_DEGREE + 1
MIN_ARC_S = 1e-3             # shorter arcs (a switch pair at round-off distance) join a neighbour
POINTS_PER_REV = 200
MAX_STEP_S = {"mee": 60.0, "two_body_cartesian": 86400.0, "cr3bp": 1800.0}
MAX_REFINE = 12
MAX_STATES = 2_000_000


@dataclass
class States:
    """Samples of a leg in the export frame (n rows).

    Parameters
    ----------
    r_km, v_km_s : array (n, 3)
        Position [km] and velocity [km/s].
    m_kg : array (n,)
        Mass [kg].
    thrust_n : array (n, 3)
        Thrust vector [N] (throttle times T_max along the optimal direction).
    step_s : array (n,)
        The largest sampling step [s] the dynamics allows there (trajectory.kepler_step).
    """
    r_km: np.ndarray
    v_km_s: np.ndarray
    m_kg: np.ndarray
    thrust_n: np.ndarray
    step_s: np.ndarray

    def rows(self, sl: slice) -> States:
        return States(self.r_km[sl], self.v_km_s[sl], self.m_kg[sl], self.thrust_n[sl],
                      self.step_s[sl])


@dataclass
class Piece:
    """[t0_s, t1_s] [s from departure] of one leg at constant throttle (0 or 1)."""
    t0_s: float
    t1_s: float
    throttle: float

    @property
    def duration_s(self) -> float:
        return self.t1_s - self.t0_s


@dataclass
class Leg:
    """One continuous propagation: its arcs and how to evaluate it.

    Parameters
    ----------
    label : str
        What it is ("transfer", "leg 2: free point 1 -> free point 2", "spiral", ...).
    pieces : list of Piece
        Its arcs, in order, covering it.
    evaluate : callable
        (t_s (n,) [s from departure], throttle (n,)) -> States in the export frame.
    native : callable
        t_s (n,) -> the dynamics' own time (Trajectory.native_time).
    """
    label: str
    pieces: list
    evaluate: Callable
    native: Callable


@dataclass
class Arc:
    """One sampled arc: an OEM segment, and rows of the CSV."""
    label: str
    leg: int                     # index into the trajectory's legs
    throttle: float
    t_s: np.ndarray              # s from departure
    t_native: np.ndarray
    r_km: np.ndarray
    v_km_s: np.ndarray
    m_kg: np.ndarray
    thrust_n: np.ndarray


@dataclass
class Trajectory:
    """A sampled transfer with what the formats need to say about it.

    Parameters
    ----------
    dynamics : str
        "mee", "two_body_cartesian" or "cr3bp".
    name : str
        The problem's name (OEM OBJECT_NAME).
    object_id : str
        OEM OBJECT_ID (the run id, or the problem's name).
    frame : Frame
        The export frame.
    epoch0_ns : int
        Epoch of t_s = 0 (departure) [TDB ns since 2000-01-01T00:00:00 TDB].
    native_time : str
        CSV column of the dynamics' own time: "t_tu" (paper 000's or the CR3BP's time unit)
        or "t_mjd2000" (TDB days).
    arcs : list of Arc
    comments : list of str
        Header COMMENT lines: conventions, the source, mass.
    step_s : float or None
        The uniform step asked for (None: adaptive).
    time_system : str
        OEM TIME_SYSTEM ("TDB").
    """
    dynamics: str
    name: str
    object_id: str
    frame: Frame
    epoch0_ns: int
    native_time: str
    arcs: list
    comments: list = field(default_factory=list)
    step_s: float | None = None
    time_system: str = "TDB"

    def epochs_ns(self, arc: Arc) -> list[int]:
        """The arc's epochs [TDB ns since 2000-01-01T00:00:00], exact integers."""
        return [self.epoch0_ns + n for n in elapsed_ns(arc.t_s)]

    @property
    def n_states(self) -> int:
        return sum(len(a.t_s) for a in self.arcs)


def kepler_step(d, gm, max_step_s: float, time_unit_s: float = 1.0) -> np.ndarray:
    """min(max_step_s, P / POINTS_PER_REV) [s], P = 2 pi sqrt(d^3 / gm) the period of a
    circular orbit at distance d (any units with gm's; times in time_unit_s)."""
    period = 2.0 * math.pi * np.sqrt(np.asarray(d, float) ** 3 / gm) * time_unit_s
    return np.minimum(max_step_s, period / POINTS_PER_REV)


def pieces(edges, throttles) -> list[Piece]:
    """Pieces between consecutive edges [s] with their throttles; empty ones dropped, one
    shorter than MIN_ARC_S joined to the next (the last to the previous), neighbours of
    equal throttle joined (a propagation that stopped on a guard, not a switch)."""
    ps = [Piece(float(a), float(b), float(u)) for a, b, u in zip(edges[:-1], edges[1:], throttles)
          if b > a]
    while True:
        ps = _coalesce(ps)
        short = [i for i, p in enumerate(ps) if p.duration_s < MIN_ARC_S]
        if len(ps) < 2 or not short:
            return ps
        i = short[0]
        if i + 1 < len(ps):
            ps[i + 1].t0_s = ps[i].t0_s
        else:
            ps[i - 1].t1_s = ps[i].t1_s
        del ps[i]


def _coalesce(ps: list[Piece]) -> list[Piece]:
    out = []
    for p in ps:
        if out and out[-1].throttle == p.throttle:
            out[-1].t1_s = p.t1_s
        else:
            out.append(p)
    return out


def uniform_grid(t0_s: float, t1_s: float, step_s: float) -> np.ndarray:
    """[t0, t1] at a step of at most step_s, at least MIN_POINTS points."""
    n = max(MIN_POINTS, math.ceil((t1_s - t0_s) / step_s - 1e-9) + 1)
    _check_size(n)
    return np.linspace(t0_s, t1_s, n)


def _check_size(n: int) -> None:
    if n > MAX_STATES:
        raise ExportError(f"sampling: an arc would need {n} states (more than {MAX_STATES}); "
                          f"give a larger step (--step-s)")


def equidistributed(t: np.ndarray, h: np.ndarray) -> np.ndarray:
    """A grid on [t[0], t[-1]] with equal increments (<= 1) of the integral of dt / h, 1/h
    linear between the samples (t, h); at least MIN_POINTS points."""
    w = np.concatenate([[0.0], np.cumsum(np.diff(t) * 0.5 * (1.0 / h[1:] + 1.0 / h[:-1]))])
    n = max(MIN_POINTS - 1, math.ceil(w[-1] - 1e-9))
    _check_size(n)
    g = np.interp(np.linspace(0.0, w[-1], n + 1), w, t)
    g[0], g[-1] = t[0], t[-1]
    return g


def resolved(t: np.ndarray, h: np.ndarray) -> bool:
    """Whether every interval of t is within 1.25 of the step h at both of its ends."""
    return bool(np.all(np.diff(t) <= 1.25 * np.minimum(h[1:], h[:-1])))


def _evaluate(leg: Leg, grids) -> list[States]:
    t = np.concatenate(grids)
    u = np.concatenate([np.full(len(g), p.throttle) for g, p in zip(grids, leg.pieces)])
    st = leg.evaluate(t, u)
    cuts = np.cumsum([0] + [len(g) for g in grids])
    return [st.rows(slice(a, b)) for a, b in zip(cuts[:-1], cuts[1:])]


def sample_leg(leg: Leg, index: int, max_step_s: float, step_s: float | None = None) -> list[Arc]:
    """The leg's arcs, sampled (module docstring): uniform at step_s if given, else
    adaptive with at most max_step_s.

    Parameters
    ----------
    leg : Leg
        The leg.
    index : int
        Its index in the trajectory (Arc.leg).
    max_step_s : float
        The dynamics' largest step [s] (MAX_STEP_S).
    step_s : float, optional
        A uniform step [s] instead of the adaptive one.

    Returns
    -------
    list of Arc
        One per piece of the leg.
    """
    grids = [uniform_grid(p.t0_s, p.t1_s, step_s or max_step_s) for p in leg.pieces]
    states = _evaluate(leg, grids)
    for _ in range(MAX_REFINE if step_s is None else 0):
        new = [g if resolved(g, s.step_s) else equidistributed(g, s.step_s)
               for g, s in zip(grids, states)]
        if all(a is b for a, b in zip(new, grids)):
            break
        grids = new
        states = _evaluate(leg, grids)
    return [Arc(f"{leg.label}, {'powered' if p.throttle else 'coast'}", index, p.throttle, g,
                np.asarray(leg.native(g), float), s.r_km, s.v_km_s, s.m_kg, s.thrust_n)
            for p, g, s in zip(leg.pieces, grids, states)]
