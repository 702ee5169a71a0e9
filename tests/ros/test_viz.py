"""Issue 14: transfers as standard ROS messages (markers, path), rosbag2 metadata, replay."""
import json
import os
import subprocess
import time

import numpy as np
import pytest
import rclpy
import yaml
from mcap.reader import make_reader
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore

from orbit_opt.views import scene
from orbit_opt.ephemeris import body_state
from orbit_opt.solutions import SOLUTIONS_DIR
from orbit_opt_msgs import msg as M
from orbit_opt_nodes import convert, viz
from orbit_opt_nodes.runlog import read_messages

import rosutil
from rosutil import SHORT

TS = get_typestore(Stores.ROS2_JAZZY)   # rosbags' own Jazzy definitions, not the file's schema
MA, PATH = "visualization_msgs/msg/MarkerArray", "nav_msgs/msg/Path"
LINE_STRIP, SPHERE, SPHERE_LIST, DELETEALL = 4, 2, 7, 3


def _standard(raw, tname, cls):
    """Decoded by rosbags' built-in Jazzy type; its re-encoding has the same length and
    decodes in rclpy to the same message (the bytes differ only in CDR padding, which rclpy
    leaves unset)."""
    raw = bytes(raw)
    m = TS.deserialize_cdr(raw, tname)
    again = bytes(TS.serialize_cdr(m, tname))
    assert len(again) == len(raw)
    assert deserialize_message(again, cls) == deserialize_message(raw, cls)
    return m


def _pts(m):
    return np.array([[p.x, p.y, p.z] for p in m.points], float).reshape(-1, 3)


def _rgba(m):
    return tuple(np.float32(v) for v in (m.color.r, m.color.g, m.color.b, m.color.a))


def _arc_type_at(arcs, t):
    return next(a.type for a in arcs if a.t_start_s <= t <= a.t_end_s)


def _check_transfer(markers, traj, km_per_m):
    """Transfer polylines = the samples / scale, run by run; colour and ns by arc type."""
    n = len(traj.t_s)
    pos = np.asarray(traj.position_km, float).reshape(n, 3)
    t = np.asarray(traj.t_s)
    lines = [m for m in markers if m.ns.startswith("transfer_")]
    assert lines and all(m.type == LINE_STRIP for m in lines)
    start = 0
    for m in sorted(lines, key=lambda m: m.id):
        pts = _pts(m)
        stop = start + len(pts) - 1
        np.testing.assert_array_equal(pts, pos[start:stop + 1] / km_per_m)
        # the arc this polyline draws: its steps but the last (to the next run's first
        # sample) lie inside arcs of one type (midpoints: a sample may sit on a switch)
        mids = [(t[i] + t[i + 1]) / 2 for i in range(start, stop - 1) if t[i + 1] > t[i]]
        assert mids, m.ns
        kinds = {_arc_type_at(traj.arcs, tk) for tk in mids}
        powered = "_powered_" in m.ns
        assert kinds == {M.Arc.POWERED if powered else M.Arc.COAST}, (m.ns, kinds)
        assert _rgba(m) == tuple(np.float32(v) for v in viz.RGBA["powered" if powered else "coast"])
        start = stop
    assert start == n - 1   # the polylines cover every sample, in order
    return lines


# ---- without a graph --------------------------------------------------------------------------
def test_arc_polylines_split_on_throttle_share_joints_and_scale():
    pos = np.arange(30, dtype=float).reshape(10, 3) * 1000.0
    lines = scene.arc_polylines(pos, [1, 1, 1, 0, 0, 0.2, 1, 1, 1, 1], 1000.0)
    assert [(ln.powered, ln.start, ln.stop) for ln in lines] == [
        (True, 0, 3), (False, 3, 6), (True, 6, 9)]
    np.testing.assert_array_equal(lines[1].points, pos[3:7] / 1000.0)
    np.testing.assert_array_equal(scene.switch_points(lines), pos[[3, 6]] / 1000.0)
    with pytest.raises(scene.SceneError, match="position_km: 9 points for 10 samples"):
        scene.arc_polylines(pos[:9], [1] * 10)


def test_frames_say_their_scale():
    assert scene.frame("earth_inertial").scale_label == "1m_per_1000km"
    assert scene.frame("sun_icrf").scale_label == "1m_per_1e6km"
    assert scene.frame("sun_icrf").km_per_unit == 1e6
    with pytest.raises(scene.SceneError, match="trajectory.frame: unknown frame 'moon_fixed'"):
        scene.frame("moon_fixed")


def _paper001_result():
    """A TransferResult as de_manager builds it for paper 001 (convert.record_to_result), from
    the stored Earth-Mars solution with made-up samples between the two bodies."""
    with open(os.path.join(SOLUTIONS_DIR, "paper001-earth-mars.json")) as fh:
        rec = json.load(fh)
    t0, t1 = rec["legs"][0]["t0_mjd2000"], rec["legs"][-1]["t1_mjd2000"]
    days = np.linspace(0.0, t1 - t0, 1001)   # the first arc is 2.9 d
    r0, r1 = body_state("earth", t0)[0], body_state("mars", t1)[0]
    r = [list(r0 + (r1 - r0) * d / days[-1]) for d in days]
    edges = [t0] + rec["switch_times_mjd2000"] + [t1]
    on = [sum(t0 + d >= e for e in edges[1:-1]) % 2 == 0 for d in days]   # on, off, on, ...
    rec["samples"] = dict(t_days=list(days), r_km=r, m_kg=list(1500.0 - days * 0.4),
                          throttle=[1.0 if o else 0.0 for o in on], rho=[0.0] * len(days))
    res = convert.record_to_result(rec, None, run_id="r001", problem="paper001-earth-mars",
                                   status=0, error="", evaluations=0, generations=0,
                                   wall_time_s=0.0, stamp=None, method="multistep")
    res.stamp.sec, res.stamp.nanosec = 1_700_000_000, 5
    return res, rec


def test_paper001_markers_heliocentric_body_orbits_standard_bytes():
    res, rec = _paper001_result()
    arr, path = viz.build(res, None, start_ns=1_699_000_000 * 10**9)
    ma = _standard(serialize_message(arr), MA, viz.MarkerArray)
    markers = [m for m in ma.markers if m.action != DELETEALL]
    assert ma.markers[0].action == DELETEALL
    assert {m.header.frame_id for m in ma.markers} == {"sun_icrf"}
    assert all(m.ns.endswith("_1m_per_1e6km") for m in markers)
    lines = _check_transfer(markers, res.trajectory, 1e6)
    assert sum("_powered_" in m.ns for m in lines) == res.powered_arcs == 3
    sw, = [m for m in markers if m.ns.startswith("switch_points_")]
    assert sw.type == SPHERE_LIST and len(sw.points) == len(lines) - 1 == len(rec["switch_times_mjd2000"])
    orbits, marks = scene.body_orbits(rec)
    for body, pts in orbits:
        m, = [m for m in markers if m.ns == f"orbit_{body}_1m_per_1e6km"]
        np.testing.assert_array_equal(_pts(m), pts / 1e6)
    nodes, = [m for m in markers if m.ns.startswith("nodes_")]
    np.testing.assert_allclose(_pts(nodes)[1], body_state("mars", rec["nodes"][1]["t_mjd2000"])[0] / 1e6)
    sun, = [m for m in markers if m.ns.startswith("central_body_sun")]
    assert sun.type == SPHERE and sun.scale.x == pytest.approx(2 * scene.R_SUN_KM / 1e6)
    p = _standard(serialize_message(path), PATH, viz.Path)
    assert p.header.frame_id == "sun_icrf" and len(p.poses) == len(res.trajectory.t_s)
    last = p.poses[-1].header.stamp
    assert last.sec * 10**9 + last.nanosec == 1_699_000_000 * 10**9 + round(res.trajectory.t_s[-1] * 1e9)


def test_bad_results_give_clear_errors():
    res, _ = _paper001_result()
    res.trajectory.frame = "galactic"
    with pytest.raises(viz.VizError, match="trajectory.frame: unknown frame 'galactic'"):
        viz.build(res)
    res, _ = _paper001_result()
    res.trajectory.throttle = res.trajectory.throttle[:-1]
    with pytest.raises(viz.VizError, match="trajectory.throttle: 1000 values for 1001 samples"):
        viz.build(res)
    with pytest.raises(viz.VizError, match="trajectory: no samples"):
        viz.build(M.TransferResult())


# ---- a recorded run ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("viz")
    g = rosutil.Graph.pipeline(tmp, evaluators=("evaluator_1",), runs_dir=tmp / "runs")
    time.sleep(1.0)
    yield g
    g.close()


@pytest.fixture(scope="module")
def recorded(graph):
    resp = graph.request(*SHORT)
    assert resp.accepted
    graph.wait_result(resp.run_id)
    path = graph.runs_dir / f"{resp.run_id}.mcap"
    assert rosutil.wait_until(lambda: rosutil.mcap_closed(path), 20)
    raw = {}
    with open(path, "rb") as fh:
        for _, ch, msg in make_reader(fh).iter_messages():
            raw.setdefault(ch.topic, []).append(msg.data)
    logged = {}
    for topic, _, msg, _, _ in read_messages(str(path)):
        logged.setdefault(topic, []).append(msg)
    result, = logged["/orbit_opt/result"]
    assert len(result.trajectory.t_s) > 10
    return path, raw, result, logged


def test_recorded_markers_are_standard_and_equal_the_samples(recorded):
    path, raw, result, logged = recorded
    traj = result.trajectory
    assert traj.frame == "earth_inertial"
    (data,) = raw[viz.MARKERS_TOPIC]   # filed under this run: one picture, its own
    ma = _standard(data, MA, viz.MarkerArray)
    markers = [m for m in ma.markers if m.action != DELETEALL]
    assert {m.header.frame_id for m in ma.markers} == {traj.frame}
    # the recorder's key: every header carries the result's stamp
    assert {(m.header.stamp.sec, m.header.stamp.nanosec) for m in ma.markers} == {
        (result.stamp.sec, result.stamp.nanosec)}
    lines = _check_transfer(markers, traj, 1000.0)
    assert sum("_powered_" in m.ns for m in lines) == result.powered_arcs >= 1
    problem, = [p for p in logged["/orbit_opt/problems"][-1].problems if p.name == result.problem]
    for label, pts in scene.reference_orbits(problem):
        m, = [m for m in markers if m.ns == label.replace(" ", "_") + "_1m_per_1000km"]
        np.testing.assert_array_equal(_pts(m), pts / 1000.0)
    earth, = [m for m in markers if m.ns == "central_body_earth_1m_per_1000km"]
    assert earth.type == SPHERE and earth.scale.x == pytest.approx(2 * 6378.136 / 1000.0)
    sw, = [m for m in markers if m.ns.startswith("switch_points_")]
    assert len(sw.points) == len(lines) - 1


def test_recorded_path_follows_the_trajectory_times(recorded):
    path, raw, result, _ = recorded
    traj = result.trajectory
    (data,) = raw[viz.PATH_TOPIC]
    p = _standard(data, PATH, viz.Path)
    n = len(traj.t_s)
    assert p.header.frame_id == traj.frame and len(p.poses) == n
    xyz = np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z] for q in p.poses])
    np.testing.assert_array_equal(xyz, np.asarray(traj.position_km).reshape(n, 3) / 1000.0)
    ns = np.array([q.header.stamp.sec * 10**9 + q.header.stamp.nanosec for q in p.poses])
    expect = np.array([round(t * 1e9) for t in traj.t_s])
    assert np.all(np.abs((ns - ns[0]) - (expect - expect[0])) <= 1)
    assert ns[0] <= result.stamp.sec * 10**9 + result.stamp.nanosec   # run start before its end
    assert {q.header.frame_id for q in p.poses} == {traj.frame}


def test_metadata_record_names_the_distro_as_rosbag2_does(recorded, tmp_path):
    path, raw, _, _ = recorded
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        header, summary = reader.get_header(), reader.get_summary()
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
    assert header.profile == "ros2" and header.library.startswith("orbit_opt")
    assert len(records) == 2   # at open and at close, like rosbag2's sequential writer
    final = records[-1].metadata
    assert final["ROS_DISTRO"] == "jazzy"
    meta = yaml.safe_load(final["serialized_metadata"])
    # every key rosbag2_storage's convert<BagMetadata>::decode reads for version 9
    assert set(meta) >= {"version", "storage_identifier", "duration", "starting_time",
                         "message_count", "topics_with_message_count", "relative_file_paths",
                         "compression_format", "compression_mode", "files", "custom_data",
                         "ros_distro"}
    assert meta["version"] == 9 and meta["ros_distro"] == "jazzy"
    assert meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == summary.statistics.message_count
    counts = {ch.topic: summary.statistics.channel_message_counts[cid]
              for cid, ch in summary.channels.items()}
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"]} == counts
    assert meta["starting_time"]["nanoseconds_since_epoch"] == summary.statistics.message_start_time
    # an independent reader of that structure: rosbags' rosbag2 Reader on a bag directory
    # whose metadata.yaml is the record's YAML
    from rosbags.rosbag2 import Reader
    bag = tmp_path / "bag"
    bag.mkdir()
    os.symlink(path, bag / path.name)
    (bag / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": meta}))
    with Reader(bag) as r:
        assert r.ros_distro == "jazzy" and r.message_count == meta["message_count"]
        assert {c.topic for c in r.connections} == set(counts)
        assert sum(1 for _ in r.messages()) == meta["message_count"]


def test_report_draws_markers_top_from_the_log(recorded, tmp_path):
    path = recorded[0]
    out = tmp_path / "report"
    cli = os.path.join(rosutil.LIBEXEC, "orbit-opt")
    r = subprocess.run([cli, "report", str(path), "--out", str(out)], capture_output=True,
                       text=True, env=rosutil.ros_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    png = out / "markers_top.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    assert json.loads((out / "summary.json").read_text())["figures"]["markers_top"] == "markers_top.png"


def test_recorder_files_pictures_by_result_stamp_in_either_order(graph, tmp_path):
    # the recorder's own callback, fed directly: markers before the result, and after it
    from orbit_opt_nodes.recorder import PENDING_MAX, TOPICS, Recorder
    rec = Recorder()
    rec.output_dir = str(tmp_path)
    info = {t[0]: t for t in TOPICS}

    def feed(topic, msg):
        _, tname, cls, qos, how = info[topic]
        rec.on_raw(topic, tname, cls, qos, how, serialize_message(msg))
    try:
        for k, markers_first in enumerate((True, False)):
            res, _ = _paper001_result()
            res.run_id = f"order{k}"
            now = time.time_ns()   # newer than the recorder's start: not latched history
            res.stamp.sec, res.stamp.nanosec = now // 10**9, now % 10**9
            arr, path = viz.build(res)
            order = [(viz.MARKERS_TOPIC, arr), (viz.PATH_TOPIC, path), ("/orbit_opt/result", res)]
            for topic, msg in (order if markers_first else order[::-1]):
                feed(topic, msg)
            rec.close_run(res.run_id)
            topics = [t for t, *_ in read_messages(str(tmp_path / f"order{k}.mcap"))]
            assert sorted(topics) == sorted(t for t, _ in order), (markers_first, topics)
        for k in range(PENDING_MAX + 4):   # pictures whose result never comes
            arr.markers[0].header.stamp.nanosec = k
            feed(viz.MARKERS_TOPIC, arr)
        assert len(rec.pending) == PENDING_MAX and not rec.writers
    finally:
        rec.destroy_node()


def test_replayer_republishes_markers_and_path(graph, recorded):
    path, raw, _, _ = recorded
    graph.stop("de_manager")   # so every picture that arrives now is the replayer's
    qos = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
    got = {viz.MARKERS_TOPIC: [], viz.PATH_TOPIC: []}
    subs = [graph.node.create_subscription(cls, topic, got[topic].append, qos, raw=True)
            for cls, topic in ((viz.MarkerArray, viz.MARKERS_TOPIC), (viz.Path, viz.PATH_TOPIC))]
    # matched subscribers per topic: the recorder and this test node
    p = graph.start("replayer", "replayer", "-p", f"file:={path}", "-p", "rate:=0.0",
                    "-p", f"topics:=['{viz.MARKERS_TOPIC}', '{viz.PATH_TOPIC}']",
                    "-p", "wait_for_subscribers:=2")
    end = time.time() + 30
    while time.time() < end and (p.poll() is None or not all(got.values())):
        rclpy.spin_once(graph.node, timeout_sec=0.05)
    graph.procs.pop("replayer")
    assert p.wait(10) == 0
    assert got[viz.MARKERS_TOPIC] == raw[viz.MARKERS_TOPIC]
    assert got[viz.PATH_TOPIC] == raw[viz.PATH_TOPIC]
    for s in subs:
        graph.node.destroy_subscription(s)
