"""Recorder throughput: 100 000 Convergence messages of one run, then its result.

  python bench/recorder.py [--messages 100000] [--rate 0]

Publishes as fast as possible (--rate 0) or at a fixed rate, then counts what the recorder
wrote (read back with our MCAP reader), the sustained messages/s and the recorder's peak RSS.
Last line: JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

LIBEXEC = os.path.join(ROOT, "ros_ws", "install", "orbit_opt_nodes", "lib", "orbit_opt_nodes")


def rss_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        return 0
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=100_000)
    ap.add_argument("--rate", type=float, default=0.0)
    args = ap.parse_args()
    os.environ.update(ROS_DOMAIN_ID=str(200 + os.getpid() % 30),
                      ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from orbit_opt_msgs import msg as M
    from orbit_opt_nodes.common import LATCHED
    from orbit_opt_nodes.runlog import read_messages
    out = tempfile.mkdtemp(prefix="recbench-")
    rec = subprocess.Popen([os.path.join(LIBEXEC, "recorder"), "--ros-args", "-p",
                            f"output_dir:={out}"], start_new_session=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node("recorder_bench")
    pub = node.create_publisher(M.Convergence, "/orbit_opt/convergence",
                                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    res_pub = node.create_publisher(M.TransferResult, "/orbit_opt/result", LATCHED)
    end = time.time() + 30
    while pub.get_subscription_count() < 1 and time.time() < end:
        time.sleep(0.1)
    time.sleep(1.0)
    msg = M.Convergence(run_id="bench", parameter_names=[f"p{i}" for i in range(8)],
                        best_parameters=[0.1] * 8)
    t0 = time.perf_counter()
    for k in range(args.messages):
        msg.generation = k
        msg.evaluations = 100 * k
        msg.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        if args.rate > 0:
            due = t0 + (k + 1) / args.rate
            while time.perf_counter() < due:
                pass
    t_pub = time.perf_counter() - t0
    time.sleep(3.0)
    res_pub.publish(M.TransferResult(run_id="bench", stamp=node.get_clock().now().to_msg()))
    path = os.path.join(out, "bench.mcap")
    end = time.time() + 120
    while time.time() < end:
        try:
            n = sum(1 for t, *_ in read_messages(path, decode=False) if t == "/orbit_opt/convergence")
            break
        except Exception:
            time.sleep(0.5)
    t_all = time.perf_counter() - t0
    peak = rss_kb(rec.pid)
    os.killpg(rec.pid, signal.SIGINT)
    rec.wait(20)
    node.destroy_node()
    rclpy.shutdown()
    out_d = {"published": args.messages, "recorded": n, "dropped": args.messages - n,
             "publish_rate_msgs_per_s": args.messages / t_pub,
             "recorded_msgs_per_s_incl_drain": n / t_all, "recorder_peak_rss_mb": peak / 1024,
             "file_mb": os.path.getsize(path) / 2**20, "target_rate": args.rate}
    print(json.dumps(out_d))


if __name__ == "__main__":
    main()
