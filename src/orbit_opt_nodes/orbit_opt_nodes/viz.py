"""A finished transfer as standard ROS messages: visualization_msgs/MarkerArray and nav_msgs/Path.

Scale: metres are the ROS unit; 1 m = 1000 km in Earth-centred frames (earth_inertial,
earth_moon_synodic), 1 m = 1e6 km heliocentric (sun_icrf: 1 AU = 149.6 m). Every namespace
ends with the scale (e.g. "transfer_powered_1m_per_1000km"), so a viewer shows it.
Points are the trajectory samples divided by that scale (orbit_opt.views.scene.arc_polylines, the
function the report's trajectory figures use as well).

Stamps: every marker header and the Path header carry the TransferResult's stamp (the recorder
files them under the run whose result has that stamp); pose k of the Path is stamped
run start + t_s[k] (run start: the time the de_manager started the run).
"""
from __future__ import annotations

import json
import re

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker

from orbit_opt.views import scene
from orbit_opt.views.scene import SceneError

from .viz_topics import MARKERS_TOPIC, PATH_TOPIC, QOS, MarkerArray, Path  # noqa: F401

RGBA = {   # powered red, coast blue as in the paper's figures
    "powered": (0.84, 0.15, 0.16, 1.0), "coast": (0.12, 0.47, 0.71, 1.0),
    "initial orbit": (0.17, 0.63, 0.17, 0.8), "final orbit": (0.58, 0.40, 0.74, 0.8),
    "body orbit": (0.6, 0.6, 0.6, 0.7), "switch": (1.0, 0.85, 0.1, 1.0),
    "node": (0.1, 0.75, 0.3, 1.0), "earth": (0.25, 0.45, 0.9, 1.0), "sun": (1.0, 0.65, 0.0, 1.0),
    "moon": (0.7, 0.7, 0.7, 1.0), "halo": (0.58, 0.40, 0.74, 0.8),
    "libration point": (0.95, 0.3, 0.8, 1.0),
}


class VizError(ValueError):
    """A result that cannot be drawn (no samples, unknown frame, inconsistent arrays)."""


def _stamp(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _pts(a) -> list:
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(a, float)]


def _marker(header, ns, mid, mtype, rgba, points=(), size=1.0, position=(0.0, 0.0, 0.0)):
    m = Marker(header=header, ns=ns, id=mid, type=mtype, action=Marker.ADD,
               lifetime=Duration(), frame_locked=False)
    m.pose = Pose(position=Point(x=float(position[0]), y=float(position[1]), z=float(position[2])),
                  orientation=Quaternion(w=1.0))
    # LINE_STRIP: scale.x = line width; SPHERE_LIST: each sphere's diameter; SPHERE: diameters
    m.scale = Vector3(x=float(size), y=float(size), z=float(size))
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    m.points = _pts(points) if len(points) else []
    return m


def _samples(traj):
    n = len(traj.t_s)
    if n == 0:
        raise VizError("trajectory: no samples")
    if len(traj.throttle) != n:
        raise VizError(f"trajectory.throttle: {len(traj.throttle)} values for {n} samples")
    try:
        return scene.frame(traj.frame), scene.positions(traj.position_km, n)
    except SceneError as exc:
        raise VizError(str(exc)) from None


def build(result, problem=None, start_ns: int = 0) -> tuple[MarkerArray, Path]:
    """(MarkerArray, Path) of result.trajectory; reference orbits from `problem` (paper 000:
    anything with initial_orbit/final_orbit and du_km) or from result.solution_json
    (paper 001: the node bodies' orbits; CR3BP: the halos, the Moon and the libration points,
    synodic frame). start_ns: the run's start [ns since the epoch]."""
    traj = result.trajectory
    frame, pos_km = _samples(traj)
    k = frame.km_per_unit
    tag = frame.scale_label
    header = Header(stamp=result.stamp, frame_id=frame.name)
    lines = scene.arc_polylines(pos_km, traj.throttle, k)
    refs, marks = list(scene.reference_orbits(problem)), []
    points, bodies = [], [(frame.body, np.asarray(frame.body_position_km, float),
                           frame.body_radius_km)]
    if result.solution_json:
        try:
            sc = scene.record_scene(json.loads(result.solution_json))
        except (SceneError, ValueError) as exc:
            raise VizError(f"solution_json: {exc}") from None
        refs += sc["curves"]
        marks, points = sc["nodes"], sc["points"]
        bodies = sc["bodies"] or bodies
    extent = max(np.max(np.abs(pos_km)) / k, frame.body_radius_km / k)
    width, dot = 0.004 * extent, 0.015 * extent   # visible at any zoom that fits the transfer

    arr = MarkerArray()
    arr.markers.append(Marker(header=header, action=Marker.DELETEALL))   # drop the last run's
    for i, ln in enumerate(lines):
        kind = "powered" if ln.powered else "coast"
        arr.markers.append(_marker(header, f"transfer_{kind}_{tag}", i, Marker.LINE_STRIP,
                                   RGBA[kind], ln.points, width))
    for i, (label, pts) in enumerate(refs):
        key = ("body orbit" if label.startswith("body orbit") else
               "halo" if " halo " in label else label)
        ns = re.sub(r"\W+", "_", label.replace("body orbit ", "orbit_"))
        arr.markers.append(_marker(header, f"{ns}_{tag}", i, Marker.LINE_STRIP, RGBA[key],
                                   pts / k, 0.6 * width))
    sw = scene.switch_points(lines)
    if len(sw):
        arr.markers.append(_marker(header, f"switch_points_{tag}", 0, Marker.SPHERE_LIST,
                                   RGBA["switch"], sw, dot))
    if marks:
        arr.markers.append(_marker(header, f"nodes_{tag}", 0, Marker.SPHERE_LIST, RGBA["node"],
                                   np.array([r for _, r in marks]) / k, 1.5 * dot))
    if points:
        arr.markers.append(_marker(header, f"libration_points_{tag}", 0, Marker.SPHERE_LIST,
                                   RGBA["libration point"],
                                   np.array([r for _, r in points]) / k, dot))
    for name, r, radius in bodies:
        # a body drawn at least as large as a node dot (the Moon is 1.7 m at 1 m = 1000 km)
        ns = f"central_body_{name}_{tag}" if name == frame.body else f"body_{name}_{tag}"
        arr.markers.append(_marker(header, ns, 0, Marker.SPHERE, RGBA[name],
                                   size=max(2.0 * radius / k, dot if name != frame.body else 0.0),
                                   position=np.asarray(r, float) / k))

    path = Path(header=header)
    for t, p in zip(traj.t_s, pos_km / k):
        ps = PoseStamped(header=Header(stamp=_stamp(start_ns + round(t * 1e9)), frame_id=frame.name))
        ps.pose = Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                       orientation=Quaternion(w=1.0))
        path.poses.append(ps)
    return arr, path


def plot_items(arr: MarkerArray) -> list[dict]:
    """A MarkerArray as plain geometry for orbit_opt.views.plots.markers_top (display units)."""
    items = []
    for m in arr.markers:
        if m.action != Marker.ADD:
            continue
        rgba = (m.color.r, m.color.g, m.color.b, m.color.a)
        o = m.pose.position
        pts = np.array([[p.x, p.y, p.z] for p in m.points], float).reshape(-1, 3) + [o.x, o.y, o.z]
        label = re.sub(r"_1m_per_.*$", "", m.ns).replace("_", " ")
        if m.type == Marker.LINE_STRIP:
            items.append(dict(kind="line", points=pts, rgba=rgba, size=m.scale.x, label=label))
        elif m.type == Marker.SPHERE:
            items.append(dict(kind="sphere", points=[[o.x, o.y, o.z]], rgba=rgba, size=m.scale.x,
                              label=label))
        elif m.type in (Marker.SPHERE_LIST, Marker.POINTS):
            items.append(dict(kind="points", points=pts, rgba=rgba, size=m.scale.x, label=label))
    return items


def scale_of(arr: MarkerArray) -> str:
    """"1 m = 1000 km" from the namespaces' scale suffix ("" if none says)."""
    for m in arr.markers:
        hit = re.search(r"_1m_per_(.+)km$", m.ns)
        if hit:
            return f"1 m = {hit.group(1)} km"
    return ""
