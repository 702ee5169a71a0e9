"""recorder: writes every run's traffic to <output_dir>/<run_id>.mcap (standard ROS 2 MCAP).

Messages arrive serialized (raw subscriptions) and are written as received: no decode and
re-encode on the way. A run's file opens at its first message and closes, with a summary,
`close_delay_s` after its TransferResult arrives (messages of a recorder that joined late can
reach it after the latched result); the latest problem catalogue is copied into each new file.
The standard visualization messages (MarkerArray, Path) have no run_id: they carry their
result's stamp in their headers (viz.py) and are filed under the run whose TransferResult has
that stamp, whichever of the two arrives first (held here until the result comes). The graph's
health (/diagnostics: evaluators, re-sends, audits, run state) and its log lines (/rosout)
have no run either: each goes into every run's file open when it arrives.
Optional: one file for the whole session (parameter per_session). Files are flushed every
`flush_period_s`, so a SIGKILL loses at most that much; SIGINT/SIGTERM close them cleanly.
"""
from __future__ import annotations

import os
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from orbit_opt_msgs import msg as M

from . import common
from . import viz_topics as viz   # not viz itself: numpy and the core would slow the start
from .runlog import RunLogWriter

# how a message finds its run: the catalogue goes into every file; the graph's health and
# logs (no run_id) into every run's file open when they arrive
CATALOG, RUN_ID, RESULT_STAMP, OPEN_RUNS = "catalog", "run_id", "result_stamp", "open_runs"
ROSOUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                    reliability=ReliabilityPolicy.RELIABLE)   # as rcl publishes /rosout
TOPICS = [  # topic, type, class, qos, how it is filed
    (f"{common.NS}/problems", "orbit_opt_msgs/msg/ProblemCatalog", M.ProblemCatalog, common.LATCHED, CATALOG),
    (f"{common.NS}/convergence", "orbit_opt_msgs/msg/Convergence", M.Convergence, common.STREAM, RUN_ID),
    (common.PROGRESS_TOPIC, "orbit_opt_msgs/msg/Progress", M.Progress, common.STREAM, RUN_ID),
    (f"{common.NS}/trajectory", "orbit_opt_msgs/msg/Trajectory", M.Trajectory, common.LATCHED, RUN_ID),
    (viz.MARKERS_TOPIC, "visualization_msgs/msg/MarkerArray", viz.MarkerArray, viz.QOS, RESULT_STAMP),
    (viz.PATH_TOPIC, "nav_msgs/msg/Path", viz.Path, viz.QOS, RESULT_STAMP),
    (f"{common.NS}/result", "orbit_opt_msgs/msg/TransferResult", M.TransferResult, common.LATCHED, RUN_ID),
    (common.DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", DiagnosticArray,
     common.DIAGNOSTICS, OPEN_RUNS),
    ("/rosout", "rcl_interfaces/msg/Log", Log, ROSOUT, OPEN_RUNS),
]
RESULT_TOPIC = f"{common.NS}/result"
PENDING_MAX = 16   # stamps of visualization messages waiting for their result


def _ns(st) -> int | None:
    if st is None or (st.sec == 0 and st.nanosec == 0):
        return None
    return st.sec * 1_000_000_000 + st.nanosec


def _stamp_ns(msg) -> int | None:
    """The message's own stamp: msg.stamp, a Path's header, a MarkerArray's first marker."""
    if hasattr(msg, "stamp"):
        return _ns(msg.stamp)
    if hasattr(msg, "header"):
        return _ns(msg.header.stamp)
    markers = getattr(msg, "markers", None)
    return _ns(markers[0].header.stamp) if markers else None


class Recorder(Node):
    def __init__(self):
        super().__init__("recorder")
        # absolute, and written back, so a client asking this node's parameters can say where
        # a run's file is
        self.output_dir = os.path.abspath(str(self.declare_parameter("output_dir", "runs").value))
        from rclpy.parameter import Parameter
        self.set_parameters([Parameter("output_dir", value=self.output_dir)])
        self.per_session = bool(self.declare_parameter("per_session", False).value)
        period = float(self.declare_parameter("flush_period_s", 1.0).value)
        self.close_delay_s = float(self.declare_parameter("close_delay_s", 0.5).value)
        os.makedirs(self.output_dir, exist_ok=True)
        self.writers: dict[str, RunLogWriter] = {}
        self.finished: set[str] = set()
        self.closing: dict = {}   # run_id -> one-shot timer
        self.catalog = None   # (bytes, log_time, publish_time)
        self.health: dict = {}   # diagnostic status name -> its latest /diagnostics record
        self.result_stamps: dict[int, str] = {}   # result stamp -> run_id, while its file is open
        self.pending: dict[int, list] = {}        # result stamp -> records waiting for the result
        self.early: dict[str, list] = {}          # run_id -> history from before this start
        self.session = None
        if self.per_session:
            name = time.strftime("session-%Y%m%d-%H%M%S") + f"-{os.getpid()}.mcap"
            self.session = RunLogWriter(os.path.join(self.output_dir, name))
        self.received = 0
        self.started_ns = time.time_ns()
        for topic, tname, cls, qos, how in TOPICS:
            # a deep reader queue absorbs bursts while a chunk is compressed and written; the
            # channel metadata keeps the publisher's profile (qos)
            sub_qos = QoSProfile(depth=10000, reliability=qos.reliability, durability=qos.durability)
            self.create_subscription(
                cls, topic,
                lambda data, t=topic, n=tname, c=cls, q=qos, h=how: self.on_raw(t, n, c, q, h, data),
                sub_qos, raw=True)
        self.create_timer(period, self.flush)
        self.get_logger().info(f"recording to {os.path.abspath(self.output_dir)}")

    def on_raw(self, topic, tname, cls, qos, how, data: bytes):
        now = time.time_ns()
        self.received += 1
        msg = deserialize_message(data, cls)
        pub = _stamp_ns(msg)
        if self.session is not None:
            self.session.write(topic, tname, data, now, pub, qos)
        if how == CATALOG:
            self.catalog = (data, now, pub)
            for w in self.writers.values():
                w.write(topic, tname, data, now, pub, qos)
            return
        if how == RESULT_STAMP:
            self.file_by_result_stamp(pub, (topic, tname, data, now, pub, qos))
            return
        if how == OPEN_RUNS:
            if topic == "/rosout" and msg.name == self.get_name():
                return            # not our own log lines: each would be written as it is logged
            if topic == common.DIAGNOSTICS_TOPIC and msg.status:
                # the latest of each publisher opens the next run's file: its health at the
                # start, however short the run
                self.health[msg.status[0].name] = (topic, tname, data, now, pub, qos)
            for w in self.writers.values():
                w.write(topic, tname, data, now, pub, qos)
            return
        run_id = msg.run_id
        if not run_id or run_id in self.finished and topic != RESULT_TOPIC:
            return
        rec = (topic, tname, data, now, pub, qos)
        w = self.writers.get(run_id)
        if w is None:
            if run_id in self.finished:
                return
            if pub is not None and pub < self.started_ns - 1_000_000_000:
                # history from before this recorder started: held until the run shows it is
                # still going (a newer message), dropped if its result is old too
                if topic == RESULT_TOPIC:
                    self.early.pop(run_id, None)
                    self.finished.add(run_id)
                else:
                    self.early.setdefault(run_id, []).append(rec)
                    while len(self.early) > PENDING_MAX:
                        self.early.pop(next(iter(self.early)))
                return
            w = RunLogWriter(os.path.join(self.output_dir, f"{run_id}.mcap"))
            self.writers[run_id] = w
            if self.catalog is not None:
                cdata, ct, cp = self.catalog
                w.write(TOPICS[0][0], TOPICS[0][1], cdata, ct, cp, TOPICS[0][3])
            for snapshot in self.health.values():
                w.write(*snapshot)
            for held in self.early.pop(run_id, []):
                w.write(*held)
            self.get_logger().info(f"run {run_id}: recording {w.path}")
        if topic == RESULT_TOPIC and pub is not None:
            self.result_stamps[pub] = run_id
            for picture in self.pending.pop(pub, []):   # its markers came first
                w.write(*picture)
        w.write(*rec)
        if topic == RESULT_TOPIC and run_id not in self.closing:
            self.closing[run_id] = self.create_timer(self.close_delay_s,
                                                     lambda r=run_id: self.close_run(r))

    def file_by_result_stamp(self, stamp, rec):
        """Into the file of the run whose result has this stamp, or held until it arrives
        (the oldest held stamps are dropped: latched pictures of runs before this recorder)."""
        if stamp is None:
            return
        w = self.writers.get(self.result_stamps.get(stamp, ""))
        if w is not None:
            w.write(*rec)
            return
        self.pending.setdefault(stamp, []).append(rec)
        while len(self.pending) > PENDING_MAX:
            self.pending.pop(next(iter(self.pending)))

    def close_run(self, run_id):
        timer = self.closing.pop(run_id, None)
        if timer is not None:
            self.destroy_timer(timer)
        w = self.writers.pop(run_id, None)
        self.finished.add(run_id)
        for st in [s for s, r in self.result_stamps.items() if r == run_id]:
            del self.result_stamps[st]
        if w is not None:
            w.close()
            self.get_logger().info(f"run {run_id}: closed {w.path} ({w.count} messages)")

    def flush(self):
        for w in list(self.writers.values()):
            w.flush()
        if self.session is not None:
            self.session.flush()

    def close(self):
        for w in list(self.writers.values()):
            w.close()
        self.writers.clear()
        if self.session is not None:
            self.session.close()


def main(args=None):
    common.spin_node(Recorder, args=args)


if __name__ == "__main__":
    main()
