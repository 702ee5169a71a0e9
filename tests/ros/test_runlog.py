"""Issue 5: MCAP run logs (recorder), replay, report, and their failure modes."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability

from orbit_opt_msgs import msg as M

import rosutil
from rosutil import SHORT


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("runlog")
    g = rosutil.Graph.pipeline(tmp, evaluators=("evaluator_1",), runs_dir=tmp / "runs")
    g.conv = []
    g.node.create_subscription(M.Convergence, "/orbit_opt/convergence", g.conv.append,
                               rosutil.STREAM_QOS())
    time.sleep(1.0)
    yield g
    g.close()


@pytest.fixture(scope="module")
def recorded(graph):
    resp = graph.request(*SHORT)
    assert resp.accepted
    _, result = graph.wait_result(resp.run_id)
    path = graph.runs_dir / f"{resp.run_id}.mcap"
    assert rosutil.wait_until(lambda: _has_summary(path), 20)
    end = time.time() + 2
    while time.time() < end:
        rclpy.spin_once(graph.node, timeout_sec=0.1)
    conv = [c for c in graph.conv if c.run_id == resp.run_id]
    return path, result, conv


_has_summary = rosutil.mcap_closed


def test_rosbags_reads_the_log_and_contents_match(recorded):
    path, result, conv = recorded
    with AnyReader([path]) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert set(topics) >= {"/orbit_opt/convergence", "/orbit_opt/result", "/orbit_opt/problems"}
        res_conn = topics["/orbit_opt/result"]
        assert res_conn.msgtype == "orbit_opt_msgs/msg/TransferResult"
        assert res_conn.ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL
        gens = []
        for conn, _, raw in reader.messages(connections=[topics["/orbit_opt/convergence"]]):
            m = reader.deserialize(raw, conn.msgtype)
            gens.append((m.generation, m.best_j_mod, m.evaluations))
        (conn, _, raw), = list(reader.messages(connections=[res_conn]))
        r = reader.deserialize(raw, conn.msgtype)
    assert gens == [(c.generation, c.best_j_mod, c.evaluations) for c in conv]
    assert len(gens) == 5
    assert r.run_id == result.run_id and r.x7f == result.x7f and r.tf_s == result.tf_s
    assert list(r.parameters) == list(result.parameters)
    assert len(r.trajectory.t_s) == len(result.trajectory.t_s)


def test_the_graph_s_health_and_logs_are_in_the_run_s_file(recorded):
    """/diagnostics (evaluators, re-sends, the run's state) and /rosout, decoded by rosbags'
    built-in Jazzy type store (no schema of ours needed for them)."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    path, result, _ = recorded
    with AnyReader([path]) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert topics["/diagnostics"].msgtype == "diagnostic_msgs/msg/DiagnosticArray"
        assert topics["/rosout"].msgtype == "rcl_interfaces/msg/Log"
        diags = [store.deserialize_cdr(raw, c.msgtype)
                 for c, _, raw in reader.messages(connections=[topics["/diagnostics"]])]
        logs = [store.deserialize_cdr(raw, c.msgtype)
                for c, _, raw in reader.messages(connections=[topics["/rosout"]])]
    names = {st.name for d in diags for st in d.status}
    # each publisher's latest status opens the file (however short the run), then every one
    # that arrives while it is open
    assert "orbit_opt: de_manager" in names and any("evaluator_1" in n for n in names), names
    assert any(result.run_id in m.msg for m in logs)


def test_mcap_reader_with_ros2_decoder_and_profile(recorded):
    path, result, conv = recorded
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert summary.statistics.message_count == sum(summary.statistics.channel_message_counts.values())
        assert summary.chunk_indexes and all(ci.compression == "zstd" for ci in summary.chunk_indexes)
        for sch in summary.schemas.values():
            assert sch.encoding == "ros2msg" and sch.name.startswith(
                ("orbit_opt_msgs/msg/", "visualization_msgs/msg/", "nav_msgs/msg/",
                 "diagnostic_msgs/msg/", "rcl_interfaces/msg/"))
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            q = ch.metadata["offered_qos_profiles"]
            for key in ("history", "depth", "reliability", "durability", "deadline", "lifespan",
                        "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions"):
                assert f"{key}:" in q
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
        decoded = [(ch.topic, m) for _, ch, _, m in reader.iter_decoded_messages()]
    conv_dec = [m for t, m in decoded if t == "/orbit_opt/convergence"]
    assert [m.generation for m in conv_dec] == [c.generation for c in conv]
    res = [m for t, m in decoded if t == "/orbit_opt/result"][0]
    assert res.j_mod == result.j_mod and res.powered_arcs == result.powered_arcs
    # publish time is the header stamp, log time the receive time
    with open(path, "rb") as fh:
        for _, ch, msg in make_reader(fh).iter_messages(topics=["/orbit_opt/result"]):
            assert msg.publish_time == result.stamp.sec * 10**9 + result.stamp.nanosec
            assert msg.log_time >= msg.publish_time


def test_replay_reproduces_the_sequence(graph, recorded, tmp_path):
    path, result, conv = recorded
    got = []
    sub = graph.node.create_subscription(M.Convergence, "/orbit_opt/convergence",
                                         lambda m: got.append(m), rosutil.STREAM_QOS())
    results = []
    sub2 = graph.node.create_subscription(M.TransferResult, "/orbit_opt/result",
                                          lambda m: results.append(m), 10)
    # matched subscribers per topic: the recorder and two of this test node's subscriptions
    p = graph.start("replayer", "replayer", "-p", f"file:={path}", "-p", "rate:=0.0",
                    "-p", "topics:=['/orbit_opt/convergence', '/orbit_opt/result']",
                    "-p", "wait_for_subscribers:=3")
    end = time.time() + 30
    while time.time() < end and p.poll() is None:
        rclpy.spin_once(graph.node, timeout_sec=0.05)
    for _ in range(20):
        rclpy.spin_once(graph.node, timeout_sec=0.05)
    graph.procs.pop("replayer")
    assert p.returncode == 0
    mine = [m for m in got if m.run_id == result.run_id]
    assert [(m.generation, m.best_j_mod) for m in mine] == [(c.generation, c.best_j_mod) for c in conv]
    assert any(r.run_id == result.run_id and r.x7f == result.x7f for r in results)
    graph.node.destroy_subscription(sub)
    graph.node.destroy_subscription(sub2)


def test_report_figures_and_summary_match_result(recorded, tmp_path):
    path, result, _ = recorded
    out = tmp_path / "report"
    cli = os.path.join(rosutil.LIBEXEC, "orbit-opt")
    r = subprocess.run([cli, "report", str(path), "--out", str(out)], capture_output=True,
                       text=True, env=rosutil.ros_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    for name in ("convergence", "trajectory", "switching_function", "alpha", "beta", "mass_ratio"):
        png = out / f"{name}.png"
        assert png.stat().st_size > 5000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    s = json.loads((out / "summary.json").read_text())
    assert s["x7f"] == result.x7f and s["tf_s"] == result.tf_s and s["J_mod"] == result.j_mod
    assert s["powered_arcs"] == result.powered_arcs
    assert s["residuals"] == dict(zip(result.residual_names, result.residuals))
    assert s["evaluations"] == result.evaluations
    assert "x7f" in (out / "summary.md").read_text()
    runs = subprocess.run([cli, "runs", "--dir", str(path.parent), "--json"], capture_output=True,
                          text=True, env=rosutil.ros_env(), timeout=60)
    rows = json.loads(runs.stdout)
    assert any(row.get("run_id") == result.run_id and row["x7f"] == result.x7f for row in rows)


def _long_run_into(graph, recorder_name, out_dir):
    rec = graph.start(recorder_name, "recorder", "-r", f"__node:={recorder_name}",
                      "-p", f"output_dir:={out_dir}", "-p", "flush_period_s:=0.2")
    # the recorder's subscriptions discovered (a loaded machine took longer than a fixed 2 s)
    assert rosutil.wait_until(lambda: any(
        i.node_name == recorder_name
        for i in graph.node.get_subscriptions_info_by_topic("/orbit_opt/convergence")), 60)
    time.sleep(2.0)
    resp = graph.request("method=ihm", "de.population=16", "de.max_generations=100000", "de.seed=5")
    assert resp.accepted
    assert rosutil.wait_until(lambda: graph.status(resp.run_id).runs[0].generation >= 8, 120)
    time.sleep(1.0)
    return rec, resp.run_id


def _cancel(graph, run_id):
    from orbit_opt_msgs import srv as S
    graph.call(S.CancelRun, "/orbit_opt/cancel", S.CancelRun.Request(run_id=run_id))
    graph.wait_result(run_id, timeout=30)


def test_recorder_sigint_leaves_a_file_with_summary(graph, tmp_path):
    rec, run_id = _long_run_into(graph, "recorder_int", tmp_path)
    assert rosutil.stop(graph.procs.pop("recorder_int"), signal.SIGINT) == 0
    _cancel(graph, run_id)
    path = tmp_path / f"{run_id}.mcap"
    assert _has_summary(path)
    with AnyReader([path]) as reader:
        assert sum(c.msgcount for c in reader.connections) >= 8


def test_recorder_sigkill_leaves_readable_chunks(graph, tmp_path):
    rec, run_id = _long_run_into(graph, "recorder_kill", tmp_path)
    os.killpg(graph.procs.pop("recorder_kill").pid, signal.SIGKILL)
    rec.wait(10)
    _cancel(graph, run_id)
    path = tmp_path / f"{run_id}.mcap"
    assert not _has_summary(path)
    from orbit_opt_nodes.runlog import LogError, read_messages
    n = 0
    try:
        for topic, _, msg, _, _ in read_messages(str(path)):
            if topic == "/orbit_opt/convergence":
                n += 1
    except LogError:
        pass   # the torn tail after the last complete chunk
    assert n >= 5


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty"])
def test_corrupt_logs_give_clear_errors(recorded, tmp_path, damage):
    path, _, _ = recorded
    bad = tmp_path / f"bad-{damage}.mcap"
    data = path.read_bytes()
    if damage == "truncate":
        bad.write_bytes(data[: len(data) // 3])
    elif damage == "garbage":
        bad.write_bytes(data[:40] + os.urandom(len(data) - 40))
    else:
        bad.write_bytes(b"")
    cli = os.path.join(rosutil.LIBEXEC, "orbit-opt")
    r = subprocess.run([cli, "report", str(bad), "--out", str(tmp_path / "o")], capture_output=True,
                       text=True, env=rosutil.ros_env(), timeout=60)
    if damage == "truncate" and r.returncode == 0:
        pass   # a truncated log with intact early chunks is still reportable
    else:
        assert r.returncode == 2 and "error:" in r.stderr
    assert "Traceback" not in r.stderr
    rp = subprocess.run([os.path.join(rosutil.LIBEXEC, "replayer"), "--ros-args", "-p",
                         f"file:={bad}", "-p", "rate:=0.0"], capture_output=True, text=True,
                        env=rosutil.ros_env(), timeout=60)
    assert "Traceback" not in rp.stderr
    if damage != "truncate":
        assert rp.returncode == 2 and "error:" in rp.stderr


def test_recorder_that_joins_mid_run_still_has_the_runs_first_generations(graph, tmp_path):
    # streams keep their last 100 messages (transient local): a recorder whose subscription
    # matches after a run has started (as when `up` and a first short request race) gets them
    # (population 300: a few generations a second, well inside the 100 kept while it starts)
    resp = graph.request("method=ihm", "de.population=300", "de.max_generations=100000", "de.seed=5")
    assert resp.accepted
    assert rosutil.wait_until(lambda: graph.status(resp.run_id).runs[0].generation >= 3, 120)
    graph.start("recorder_late", "recorder", "-r", "__node:=recorder_late",
                "-p", f"output_dir:={tmp_path}", "-p", "flush_period_s:=0.2")
    path = tmp_path / f"{resp.run_id}.mcap"
    assert rosutil.wait_until(path.exists, 60)
    _cancel(graph, resp.run_id)
    assert rosutil.wait_until(lambda: _has_summary(path), 20)
    assert rosutil.stop(graph.procs.pop("recorder_late")) == 0
    from orbit_opt_nodes.runlog import read_messages
    gens = [m.generation for t, _, m, _, _ in read_messages(str(path)) if t == "/orbit_opt/convergence"]
    assert gens[:3] == [0, 1, 2] and gens == sorted(gens), gens[:10]


def test_a_file_being_written_is_listed_as_recording_and_a_killed_one_as_truncated(tmp_path):
    from rclpy.serialization import serialize_message

    from orbit_opt_nodes import report
    from orbit_opt_nodes.runlog import RunLogWriter
    w = RunLogWriter(str(tmp_path / "live.mcap"))
    w.write("/orbit_opt/convergence", "orbit_opt_msgs/msg/Convergence",
            serialize_message(M.Convergence(run_id="live")), 1, 1)
    w.flush()
    # a writer in another process, killed before it closes its file
    code = ("import sys, os, signal\n"
            "from orbit_opt_nodes.runlog import RunLogWriter\n"
            "w = RunLogWriter(sys.argv[1]); w.flush(); os.kill(os.getpid(), signal.SIGKILL)\n")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "killed.mcap")],
                   env=rosutil.ros_env())
    rows = {r["file"]: r for r in report.list_runs(str(tmp_path))}
    assert rows["live.mcap"].get("recording") is True
    assert not rows["killed.mcap"].get("recording") and "log_error" in rows["killed.mcap"]
    w.close()
    rows = {r["file"]: r for r in report.list_runs(str(tmp_path))}
    assert not rows["live.mcap"].get("recording")


def test_results_are_listed_in_their_dynamics_own_terms():
    from orbit_opt_nodes.cli import headline, run_name
    p000 = {"x7f": 0.19447, "tf_s": 38532.0, "J_mod": 1e-12, "powered_arcs": 4,
            "parameters": {"tf_s": 38532.0}}
    p001 = {"m_f_kg": 1295.6856, "tf_s": 500 * 86400.0, "powered_arcs": 3, "x7f": 0.86,
            "J_mod": 0.0, "parameters": {"t0_mjd2000": 4258.8}}
    assert headline(p000).startswith("x7f 0.19447  t_f 38532.0 s  J_mod")
    assert headline(p001).startswith("m_f 1295.6856 kg  TOF 500.000 d") and "x7f" not in \
        headline(p001)
    assert run_name("paper000-global", []) == "paper000-global"
    assert run_name("paper000-global", ["de.seed=5", "method=ihm"]) == \
        "paper000-global+2 overrides"
