"""Run logs as standard ROS 2 MCAP (profile "ros2"), the way rosbag2's mcap plugin writes them.

Schema: name "pkg/msg/Type", encoding "ros2msg", text = the root .msg followed by each
dependency once, each preceded by a line of 80 '=' and "MSG: pkg/Type". Messages: CDR from
rclpy's serializer. Channel metadata: the full offered_qos_profiles YAML list and the type
hash (RIHS01), so latching survives replay and rosbags/ros2 bag accept the file.
Metadata: a record named "rosbag2" with "serialized_metadata" (the bag's BagMetadata as YAML,
version 9, ros_distro included) and "ROS_DISTRO", written at open and again at close, as
rosbag2's Jazzy writer does (rosbag2_storage_mcap/src/mcap_storage.cpp update_metadata;
rosbag2_cpp sequential_writer.cpp open/close): `ros2 bag info` then names the distro.
"""
from __future__ import annotations

import fcntl
import importlib
import json
import os
import re
import threading

import yaml

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

SEPARATOR = "=" * 80
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
INFINITE = {"sec": 9223372036, "nsec": 854775807}   # rmw's "infinite" duration, as rosbag2 writes
# rosbag2 takes $ROS_DISTRO; our environment (PyPI wheels) does not set it, and every pinned
# ROS wheel is a Jazzy build
ROS_DISTRO = os.environ.get("ROS_DISTRO") or "jazzy"
LIBRARY = "orbit_opt 0.1.0 (python mcap)"   # rosbag2 writes "libmcap <version>" here
NO_TIME = 2**63 - 1   # rosbag2's starting_time before the first message (nanoseconds::max)


class LogError(Exception):
    """A run log that cannot be read (missing, corrupt, truncated, not a run log)."""


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 3:
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"bad type name {type_name!r}")


def _msg_text(pkg: str, name: str) -> str:
    try:
        share = get_package_share_directory(pkg)
    except PackageNotFoundError:
        raise LogError(f"message package {pkg!r} not found in AMENT_PREFIX_PATH")
    with open(os.path.join(share, "msg", f"{name}.msg")) as fh:
        return fh.read()


def _deps(pkg: str, text: str) -> list[str]:
    """Non-primitive field types of a .msg text, as 'pkg/Type', in field order."""
    out = []
    for line in text.splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) < 2 or "=" in words[1]:
            continue   # blank, comment, or a constant (always primitive)
        ftype = re.sub(r"\[[^\]]*\]$", "", words[0])     # arrays: T[], T[N], T[<=N]
        ftype = re.sub(r"<=\d+$", "", ftype)              # bounded strings
        if ftype in PRIMITIVES:
            continue
        out.append(ftype if "/" in ftype else f"{pkg}/{ftype}")
    return out


def message_definition(type_name: str) -> str:
    """ros2msg schema text for 'pkg/msg/Type' (root, then each dependency once)."""
    pkg, name = _split(type_name)
    root = _msg_text(pkg, name)
    parts, seen = [root], set()
    stack = list(reversed(_deps(pkg, root)))
    while stack:
        dep = stack.pop()
        dpkg, dname = _split(dep)
        key = f"{dpkg}/{dname}"
        if key in seen:
            continue
        seen.add(key)
        text = _msg_text(dpkg, dname)
        parts.append(f"{SEPARATOR}\nMSG: {dpkg}/{dname}\n{text}")
        stack.extend(reversed(_deps(dpkg, text)))
    return "\n".join(p.rstrip("\n") for p in parts) + "\n"


def type_hash(type_name: str) -> str:
    pkg, name = _split(type_name)
    try:
        with open(os.path.join(get_package_share_directory(pkg), "msg", f"{name}.json")) as fh:
            hashes = json.load(fh)["type_hashes"]
        return next(h["hash_string"] for h in hashes if h["type_name"] == f"{pkg}/msg/{name}")
    except (OSError, KeyError, StopIteration, PackageNotFoundError, ValueError):
        return ""


def _dur(d) -> dict:
    ns = d.nanoseconds
    if ns == 0:   # rmw default = infinite
        return dict(INFINITE)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_yaml(qos: QoSProfile) -> str:
    """The offered_qos_profiles list as rosbag2 (Jazzy) writes it."""
    # one table per policy: the rclpy policies are IntEnums whose values collide
    history = {HistoryPolicy.KEEP_LAST: "keep_last", HistoryPolicy.KEEP_ALL: "keep_all"}
    reliability = {ReliabilityPolicy.RELIABLE: "reliable",
                   ReliabilityPolicy.BEST_EFFORT: "best_effort"}
    durability = {DurabilityPolicy.VOLATILE: "volatile",
                  DurabilityPolicy.TRANSIENT_LOCAL: "transient_local"}
    liveliness = {LivelinessPolicy.AUTOMATIC: "automatic",
                  LivelinessPolicy.MANUAL_BY_TOPIC: "manual_by_topic"}

    def d(x):
        v = _dur(x)
        return f"\n    sec: {v['sec']}\n    nsec: {v['nsec']}"
    return (f"- history: {history.get(qos.history, 'system_default')}\n  depth: {qos.depth}\n"
            f"  reliability: {reliability.get(qos.reliability, 'system_default')}\n"
            f"  durability: {durability.get(qos.durability, 'system_default')}\n"
            f"  deadline:{d(qos.deadline)}\n  lifespan:{d(qos.lifespan)}\n"
            f"  liveliness: {liveliness.get(qos.liveliness, 'automatic')}\n"  # rmw resolves the default to automatic
            f"  liveliness_lease_duration:{d(qos.liveliness_lease_duration)}\n"
            f"  avoid_ros_namespace_conventions: false\n")


def qos_from_yaml(text: str) -> QoSProfile:
    items = yaml.safe_load(text) or [{}]
    it = items[0]
    durable = str(it.get("durability", "volatile")).lower() in ("transient_local", "1")
    best = str(it.get("reliability", "reliable")).lower() in ("best_effort", "2")
    return QoSProfile(depth=int(it.get("depth", 10)) or 10,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best else ReliabilityPolicy.RELIABLE)


def message_class(type_name: str):
    pkg, name = _split(type_name)
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError):
        raise LogError(f"unknown message type {type_name!r}")


class RunLogWriter:
    """Streams messages into one MCAP file; memory stays bounded (chunks of `chunk_size`)."""

    def __init__(self, path: str, chunk_size: int = 256 * 1024):
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self.path = path
        self._fh = open(path, "wb")
        # held while the file is being written, released at close or when the process dies:
        # a reader tells a recording file from a truncated one by it (being_written)
        fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        self._w = Writer(self._fh, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._w.start(profile="ros2", library=LIBRARY)
        self._schemas = {}
        self._channels = {}
        self._seq = {}
        self._topics = {}   # topic -> (type, qos yaml, type hash), for the rosbag2 metadata
        self._t = [NO_TIME, 0]   # first, last log time
        self._add_bag_metadata()
        self._lock = threading.Lock()
        self.count = 0
        self.closed = False

    def write(self, topic: str, type_name: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, qos: QoSProfile | None = None):
        with self._lock:
            if self.closed:
                return
            ch = self._channels.get(topic)
            if ch is None:
                sid = self._schemas.get(type_name)
                if sid is None:
                    sid = self._w.register_schema(type_name, "ros2msg",
                                                  message_definition(type_name).encode())
                    self._schemas[type_name] = sid
                meta = {"offered_qos_profiles": qos_yaml(qos or QoSProfile(depth=10))}
                h = type_hash(type_name)
                if h:
                    meta["topic_type_hash"] = h
                ch = self._w.register_channel(topic, "cdr", sid, meta)
                self._channels[topic] = ch
                self._topics[topic] = (type_name, meta["offered_qos_profiles"], h)
            seq = self._seq.get(topic, 0)
            self._seq[topic] = seq + 1
            self._t = [min(self._t[0], log_time_ns), max(self._t[1], log_time_ns)]
            self._w.add_message(ch, log_time=log_time_ns, data=bytes(data),
                                publish_time=publish_time_ns or log_time_ns, sequence=seq)
            self.count += 1

    def _add_bag_metadata(self):
        meta = bag_metadata(os.path.basename(self.path), self._topics, self._seq, *self._t)
        self._w.add_metadata("rosbag2", {
            "serialized_metadata": yaml.safe_dump(meta, sort_keys=False),
            "ROS_DISTRO": ROS_DISTRO})

    def flush(self):
        with self._lock:
            if not self.closed:
                self._w.flush()

    def close(self):
        with self._lock:
            if self.closed:
                return
            self.closed = True
            self._add_bag_metadata()
            self._w.finish()
            self._fh.close()


def being_written(path: str) -> bool:
    """Whether a recorder is writing the file now (it holds its lock; a recorder that was
    killed holds none, so its file reads as truncated, not as recording)."""
    try:
        with open(path, "rb") as fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
    except OSError:
        return False
    return False


def bag_metadata(file_name: str, topics: dict, counts: dict, t_first: int, t_last: int) -> dict:
    """rosbag2's BagMetadata (version 9) as its YAML encoder lays it out (rosbag2_storage
    yaml.hpp convert<BagMetadata>): every key its decoder reads, none optional."""
    n = sum(counts.values())
    start, dur = (t_first, t_last - t_first) if n else (NO_TIME, 0)
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": dur},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": n,
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic, "type": tname, "serialization_format": "cdr",
                                "offered_qos_profiles": yaml.safe_load(qos),
                                "type_description_hash": h},
             "message_count": counts.get(topic, 0)}
            for topic, (tname, qos, h) in topics.items()],
        "compression_format": "",   # chunk compression is the storage's, as with rosbag2's mcap
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": dur}, "message_count": n}],
        "custom_data": {},
        "ros_distro": ROS_DISTRO,
    }


def read_messages(path: str, topics=None, decode: bool = True):
    """Yield (topic, type_name, message or raw bytes, log_time_ns, qos_yaml) in log order.

    A file without a summary (writer killed) is read record by record up to its last
    complete chunk. Any corruption raises LogError with the reason.
    """
    if not os.path.isfile(path):
        raise LogError(f"{path}: no such file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
            if head != b"\x89MCAP0\r\n":
                raise LogError(f"{path}: not an MCAP file")
            fh.seek(0)
            try:
                summary = make_reader(fh).get_summary()
            except Exception:
                summary = None
            fh.seek(0)
            # no summary (writer killed): stream record by record up to the torn tail
            reader = make_reader(fh) if summary is not None else NonSeekingReader(fh)
            classes = {}
            try:
                it = reader.iter_messages(topics=topics, log_time_order=summary is not None)
                for schema, channel, message in it:
                    tname = schema.name if schema else ""
                    payload = message.data
                    if decode:
                        cls = classes.get(tname) or classes.setdefault(tname, message_class(tname))
                        payload = deserialize_message(message.data, cls)
                    yield (channel.topic, tname, payload, message.log_time,
                           channel.metadata.get("offered_qos_profiles", ""))
            except (McapError, EOFError, ValueError, KeyError) as exc:
                if summary is not None:
                    raise LogError(f"{path}: corrupt ({type(exc).__name__}: {exc})")
                raise LogError(f"{path}: truncated or corrupt after the last complete chunk "
                               f"({type(exc).__name__}: {exc})")
    except LogError:
        raise
    except Exception as exc:   # any other decoder failure is a corrupt file too
        raise LogError(f"{path}: unreadable run log ({type(exc).__name__}: {exc})")
