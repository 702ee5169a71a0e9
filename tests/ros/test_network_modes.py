"""Issue 25: who may join. `orbit-opt up` is reachable from its own machine only by default
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for every node it starts); `--network multihost`
lets other hosts in, by multicast discovery or by `--peers` (ROS_STATIC_PEERS). Two network
namespaces stand for two hosts on one segment."""
import os
import subprocess
import time

import netns
import pytest
import rosutil

CLI = os.path.join(rosutil.LIBEXEC, "orbit-opt")

pytestmark = pytest.mark.skipif(netns.available() is not None,
                                reason=f"network namespaces: {netns.available()}")


def _up(h, *args):
    p = h.popen("A", [CLI, "up", "--evaluators", "0", "--no-record", "--no-refiner", *args],
                log_path=str(h.tmp / f"up{len(h.procs)}.log"))
    time.sleep(6)            # the problem server's start
    return p


def _problems(h, host: str, **env) -> subprocess.CompletedProcess:
    """`orbit-opt problems` from a host, with that host's default discovery (or `env`)."""
    # 10 s: discovery on a segment takes well under a second here
    return subprocess.run(["ip", "netns", "exec", h.ns[host], CLI, "problems",
                           "--service-timeout", "10"],
                          env={**h.env(), **env}, capture_output=True, text=True, timeout=120)


@pytest.fixture
def hosts(tmp_path):
    h = netns.Hosts(("A", "B"), tmp=str(tmp_path))
    h.tmp = tmp_path
    try:
        yield h
    finally:
        h.close()


def _child_env(pid: int) -> dict:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    child = int(out.split()[0])
    with open(f"/proc/{child}/environ", "rb") as fh:
        items = [x.split(b"=", 1) for x in fh.read().split(b"\0") if b"=" in x]
    return {k.decode(): v.decode() for k, v in items}


def test_the_default_graph_is_reachable_from_its_own_machine_only(hosts):
    up = _up(hosts)
    # `ip netns exec` becomes orbit-opt up itself; its nodes are its children
    assert _child_env(up.pid)["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    here = _problems(hosts, "A")
    assert here.returncode == 0 and "paper000-global" in here.stdout, here.stderr
    there = _problems(hosts, "B")
    assert there.returncode != 0 and "not available" in there.stderr, there.stdout


def test_multihost_mode_lets_another_host_in_by_multicast(hosts):
    up = _up(hosts, "--network", "multihost")
    env = _child_env(up.pid)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert os.path.exists(env["FASTRTPS_DEFAULT_PROFILES_FILE"])   # the lossy-links profile
    there = _problems(hosts, "B")
    assert there.returncode == 0 and "paper000-global" in there.stdout, there.stderr


def test_multihost_with_peers_is_unicast_to_the_hosts_named(tmp_path):
    """A graph started with --peers B: host B finds it (the graph announces itself to B);
    host C, not named and left to multicast, does not. (Static peers are not an access list:
    measured, a host that names the graph's address in its own ROS_STATIC_PEERS joins too, so
    who may join is the network's to decide: docs/multihost.md.)"""
    h = netns.Hosts(("A", "B", "C"), tmp=str(tmp_path))
    h.tmp = tmp_path
    try:
        _up(h, "--network", "multihost", "--peers", "10.77.0.2")   # host B (netns.Hosts)
        named = _problems(h, "B")
        assert named.returncode == 0 and "paper000-global" in named.stdout, named.stderr
        unnamed = _problems(h, "C")
        assert unnamed.returncode != 0 and "not available" in unnamed.stderr, unnamed.stdout
    finally:
        h.close()


def test_peers_need_the_multihost_mode(hosts):
    p = subprocess.run([CLI, "up", "--peers", "10.0.0.2"], capture_output=True, text=True,
                       env=rosutil.ros_env(), timeout=60)
    assert p.returncode == 2 and "--peers needs --network multihost" in p.stderr
