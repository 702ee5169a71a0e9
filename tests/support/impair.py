"""A lossy, slow Ethernet link between two network namespaces, in user space.

Some kernels have no netem (`tc qdisc add ... netem` answers "Specified qdisc kind is unknown",
and there are no tc classifiers or iptables), so the link is two TAP devices, one in each
namespace, with this process copying frames between them: each frame is dropped with
probability `loss` and delivered `delay_s` later, both read from a JSON control file
({"loss": 0.1, "delay_s": 0.1}) whenever it changes. The frames dropped so far are written to
CONTROL_FILE.stats ({"dropped": n, "passed": m}). Closing the process removes both devices.

usage: impair.py NS_A TAP_A NS_B TAP_B CONTROL_FILE
"""
import ctypes
import fcntl
import heapq
import json
import os
import random
import select
import struct
import sys
import time

CLONE_NEWNET = 0x40000000
TUNSETIFF = 0x400454CA
IFF_TAP, IFF_NO_PI = 0x0002, 0x1000
_libc = ctypes.CDLL(None, use_errno=True)


def tap_in(ns: str, name: str) -> int:
    """A TAP device created inside namespace ns (this process enters it to do so)."""
    nsfd = os.open(f"/var/run/netns/{ns}", os.O_RDONLY)
    if _libc.setns(nsfd, CLONE_NEWNET) != 0:
        raise OSError(ctypes.get_errno(), f"setns {ns}")
    os.close(nsfd)
    fd = os.open("/dev/net/tun", os.O_RDWR)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TAP | IFF_NO_PI))
    return fd


def main():
    ns_a, tap_a, ns_b, tap_b, control = sys.argv[1:6]
    fa, fb = tap_in(ns_a, tap_a), tap_in(ns_b, tap_b)
    other = {fa: fb, fb: fa}
    rng = random.Random(13)
    loss, delay, mtime = 0.0, 0.0, None
    queue, seq, t_check = [], 0, 0.0
    dropped = passed = 0
    print("ready", flush=True)
    while True:
        now = time.monotonic()
        if now >= t_check:
            t_check = now + 0.2
            with open(control + ".stats.new", "w") as fh:
                json.dump({"dropped": dropped, "passed": passed}, fh)
            os.replace(control + ".stats.new", control + ".stats")
            try:
                m = os.stat(control).st_mtime_ns
                if m != mtime:
                    mtime = m
                    with open(control) as fh:
                        cfg = json.load(fh)
                    loss, delay = float(cfg.get("loss", 0.0)), float(cfg.get("delay_s", 0.0))
            except (OSError, ValueError):
                pass
        wait = 0.05 if not queue else max(0.0, min(0.05, queue[0][0] - now))
        ready, _, _ = select.select([fa, fb], [], [], wait)
        now = time.monotonic()
        for fd in ready:
            try:
                frame = os.read(fd, 65536)
            except OSError:
                continue
            if rng.random() < loss:
                dropped += 1
                continue
            passed += 1
            seq += 1
            heapq.heappush(queue, (now + delay, seq, other[fd], frame))
        while queue and queue[0][0] <= now:
            _, _, dst, frame = heapq.heappop(queue)
            try:
                os.write(dst, frame)
            except OSError:     # that side's link is down: the frame is lost, as on a wire
                pass


if __name__ == "__main__":
    main()
