"""What a transfer looks like in space: its samples cut into polylines per arc type, the
reference orbits (paper 000: initial and final; paper 001: the node bodies') and the frame's
central body and display scale.

The one source for the report's trajectory figures (plots.py) and the ROS markers
(orbit_opt_nodes.viz): both call arc_polylines on the same samples, so the picture in
RViz/Foxglove and the PNG show the same points.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from orbit_opt.constants import R_EARTH_KM
from orbit_opt.cr3bp.earth_moon import libration_point
from orbit_opt.ephemeris import EpochOutOfRange, body_state, record_bodies, register_all
from orbit_opt.equinoctial.elements import classical_to_mee, mee_to_cartesian
from orbit_opt.verify.cr3bp import gravity, spiral_path

R_SUN_KM = 695700.0   # IAU 2015 nominal solar radius


class SceneError(ValueError):
    """Samples or a frame that cannot be drawn (the message says which field)."""


@dataclass(frozen=True)
class Frame:
    """A trajectory frame as drawn: 1 display unit (a ROS metre) = km_per_unit km."""
    name: str
    km_per_unit: float
    body: str              # central body (at the origin unless body_position_km says)
    body_radius_km: float
    body_position_km: tuple = (0.0, 0.0, 0.0)

    @property
    def scale_label(self) -> str:
        """The scale as a marker namespace suffix, e.g. "1m_per_1000km", "1m_per_1e6km"."""
        k = self.km_per_unit
        text = f"{k:.0f}" if k < 1e5 else f"{k:.0e}".replace("e+0", "e").replace("e+", "e")
        return f"1m_per_{text}km"


# Earth-centred frames: GEO (42 164 km) at 42 m; heliocentric: 1 AU at 149.6 m.
FRAMES = {f.name: f for f in (
    Frame("earth_inertial", 1000.0, "earth", R_EARTH_KM),
    # barycentric, x from the Earth to the Moon, z along their angular velocity; the Earth
    # at x = -mu L (cr3bp.constants.EARTH_MOON)
    Frame("earth_moon_synodic", 1000.0, "earth", R_EARTH_KM, (-4671.0, 0.0, 0.0)),
    Frame("sun_icrf", 1.0e6, "sun", R_SUN_KM),
)}


def frame(name: str) -> Frame:
    try:
        return FRAMES[name]
    except KeyError:
        raise SceneError(f"trajectory.frame: unknown frame {name!r}; known: "
                         f"{', '.join(sorted(FRAMES))}") from None


@dataclass
class Polyline:
    powered: bool
    start: int             # first sample index
    stop: int              # last sample index (inclusive)
    points: np.ndarray     # (stop - start + 1, 3) positions / scale


def positions(position_km, n: int | None = None) -> np.ndarray:
    """(n, 3) array from a row-major flat or (n, 3) input; SceneError if it is not n x 3."""
    p = np.asarray(position_km, float)
    if p.ndim == 1:
        if p.size % 3:
            raise SceneError(f"position_km: {p.size} values is not a multiple of 3")
        p = p.reshape(-1, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise SceneError(f"position_km: shape {p.shape}, expected (n, 3)")
    if n is not None and len(p) != n:
        raise SceneError(f"position_km: {len(p)} points for {n} samples")
    if not np.all(np.isfinite(p)):
        raise SceneError("position_km: non-finite values")
    return p


def arc_polylines(position_km, throttle, scale_km: float = 1.0) -> list[Polyline]:
    """The samples cut into runs of equal powered flag (throttle > 0.5), divided by scale_km.

    A run's polyline ends at the next run's first sample, so consecutive polylines share
    their joint and the drawing has no gap (where the samples repeat the switch point, as
    paper 000's do, the shared point is that switch point twice).
    """
    on = np.asarray(throttle, float) > 0.5
    p = positions(position_km, len(on))
    if scale_km <= 0 or not math.isfinite(scale_km):
        raise SceneError(f"scale_km: {scale_km} must be positive")
    n = len(on)
    if n == 0:
        return []
    cuts = [0] + [i for i in range(1, n) if on[i] != on[i - 1]] + [n]
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        stop = min(b, n - 1)
        out.append(Polyline(bool(on[a]), a, stop, p[a:stop + 1] / scale_km))
    return out


def switch_points(lines: list[Polyline]) -> np.ndarray:
    """(k, 3) first point of every polyline after the first: where the engine switches."""
    pts = [ln.points[0] for ln in lines[1:]]
    return np.array(pts, float).reshape(-1, 3)


def orbit_points(a_km, e, i_deg, raan_deg, argp_deg, du_km: float, n: int = 361) -> np.ndarray:
    """(n, 3) km: one revolution of a Keplerian orbit."""
    mee = classical_to_mee(a_km / du_km, e, math.radians(i_deg), math.radians(raan_deg),
                           math.radians(argp_deg), 0.0)
    return np.array([mee_to_cartesian(np.r_[mee[:5], L])[0] * du_km
                     for L in np.linspace(0, 2 * math.pi, n)])


def reference_orbits(problem) -> list[tuple[str, np.ndarray]]:
    """Paper 000: [("initial orbit", (n,3) km), ("final orbit", ...)] of anything with
    initial_orbit / final_orbit (a_km, e, i_deg, raan_deg, argp_deg) and du_km: the core
    Problem or a TransferProblem message. [] for problems without them (paper 001)."""
    if problem is None or not hasattr(problem, "initial_orbit"):
        return []
    if getattr(problem, "dynamics", "") not in ("", "mee"):
        return []
    out = []
    for label, o in (("initial orbit", problem.initial_orbit), ("final orbit", problem.final_orbit)):
        out.append((label, orbit_points(o.a_km, o.e, o.i_deg, o.raan_deg, o.argp_deg,
                                        problem.du_km)))
    return out


def body_orbits(rec: dict, days: float = 700.0, n: int = 200):
    """Paper 001 record (stored-solution keys): ([(body, (n,3) km heliocentric ICRF) over
    `days` from departure], [(label, r_km) of each node]). Bodies in node order, once each."""
    try:
        register_all(record_bodies(rec))      # the problem's own bodies, from the record
        nodes = rec["nodes"]
        t0 = rec["legs"][0]["t0_mjd2000"]
        marks = [(f"{nd['type']} {nd['body']}",
                  np.asarray(body_state(nd["body"], nd["t_mjd2000"])[0])) for nd in nodes]
        ts = np.linspace(t0, t0 + days, n)
        orbits = [(body, np.array([body_state(body, t)[0] for t in ts]))
                  for body in dict.fromkeys(nd["body"] for nd in nodes)]
    except (KeyError, IndexError, TypeError) as exc:
        raise SceneError(f"solution record: missing {exc}") from None
    except (EpochOutOfRange, ValueError) as exc:   # e.g. 700 days past the ephemeris' end
        raise SceneError(f"body orbits: {exc}") from None
    return orbits, marks


R_MOON_KM = 1737.4


def _halo_curve(h: dict, mu: float, length_km: float, n: int = 241) -> np.ndarray:
    """(n, 3) km: one period of a record's halo (halo_state0, halo_period) in the synodic
    frame (the ballistic CR3BP flow, DOP853 at 1e-10)."""

    T = float(h["halo_period"])
    out = solve_ivp(lambda t, s: np.concatenate(
        [s[3:6], gravity(s[:3], mu)[0] + np.array([2 * s[4], -2 * s[3], 0.0])]),
        (0.0, T), np.asarray(h["halo_state0"], float), method="DOP853", rtol=1e-10,
        atol=1e-12, t_eval=np.linspace(0.0, T, n))
    return out.y[:3].T * length_km


def spiral_curve(rec: dict, per_tu: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """(t [TU from the spiral's start], (n, 3) km) of a record's spiral (the checker's
    propagation, cr3bp/check.spiral_path, at 1e-10), sampled per_tu points per TU."""
    dur = float(rec["spiral"]["duration"])
    tg = np.linspace(0.0, dur, max(2, int(per_tu * dur) + 1))
    out = spiral_path(rec, t_eval=tg, rtol=1e-10, atol=1e-12)
    return tg, out.y[:3].T * float(rec["length_unit_km"])


def cr3bp_scene(rec: dict) -> dict:
    """CR3BP record (cr3bp/store.py keys) in the synodic frame [km]: curves [(label, (n,3))]
    (the halos), powered [(label, (n,3))] (a departure spiral: thrust all the way), nodes
    [(label, r)] (departure and arrival points), points [(label, r)] (the libration points
    of the halos), bodies [(name, r, radius km)] (Earth, Moon)."""
    try:
        mu, L = float(rec["mu"]), float(rec["length_unit_km"])
        curves, points = [], []
        for side in ("departure", "arrival"):
            h = rec[side]
            if h.get("type") == "halo":
                curves.append((f"{side} halo {h['libration_point']}", _halo_curve(h, mu, L)))
        names = sorted({rec[s]["libration_point"] for s in ("departure", "arrival")
                        if rec[s].get("type") == "halo"} | {"L1", "L2"})
        points = [(n, np.asarray(libration_point(mu, n), float)[:3] * L) for n in names]
        nodes = [(f"{side}", np.asarray(rec[side]["state"][:3], float) * L)
                 for side in ("departure", "arrival")]
        powered = [("spiral (maximum thrust)", spiral_curve(rec)[1])] if rec.get("spiral") \
            else []
    except (KeyError, IndexError, TypeError) as exc:
        raise SceneError(f"solution record: missing {exc}") from None
    bodies = [("earth", np.array([-mu * L, 0.0, 0.0]), R_EARTH_KM),
              ("moon", np.array([(1.0 - mu) * L, 0.0, 0.0]), R_MOON_KM)]
    return dict(curves=curves, powered=powered, nodes=nodes, points=points, bodies=bodies)


def record_scene(rec: dict) -> dict:
    """A paper 001 record's reference geometry, by its dynamics: curves, nodes, points,
    bodies (see cr3bp_scene; two-body: the node bodies' orbits and the nodes)."""
    if rec.get("dynamics") == "cr3bp":
        return cr3bp_scene(rec)
    orbits, marks = body_orbits(rec)
    return dict(curves=[(f"body orbit {b}", pts) for b, pts in orbits], nodes=marks,
                points=[], bodies=[])
