"""Issue 25: who may join. `orbit-opt up` is reachable from its own machine only by default
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for every node it starts); `--network multihost`
lets other hosts in, by multicast discovery or by `--peers` (ROS_STATIC_PEERS);
`--network discovery-server`, through a Fast DDS Discovery Server. Network namespaces stand
for hosts on one segment."""
import json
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
    """The environment of `orbit-opt up`'s problem server."""
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    child = next(int(c) for c in out.split()
                 if b"problem_server" in open(f"/proc/{c}/cmdline", "rb").read())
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


def test_discovery_server_mode_lets_in_the_hosts_that_use_its_server(hosts):
    """`--network discovery-server` starts a Fast DDS Discovery Server with the graph. An
    evaluator on host B that names it (ROS_DISCOVERY_SERVER) joins and computes a run; a host
    left to multicast does not find the graph. The manager finds the evaluator from its
    heartbeats: a Discovery Server client learns only endpoints it has matched."""
    h = hosts
    server = "10.77.0.1:11811"    # host A (netns.Hosts)
    p = h.popen("A", [CLI, "up", "--evaluators", "0", "--no-record", "--network",
                      "discovery-server"], log_path=str(h.tmp / "up_ds.log"))
    time.sleep(6)
    env = _child_env(p.pid)
    assert env["ROS_DISCOVERY_SERVER"] == "127.0.0.1:11811"
    unnamed = _problems(h, "B")
    assert unnamed.returncode != 0 and "not available" in unnamed.stderr, unnamed.stdout
    h.extra_env["ROS_DISCOVERY_SERVER"] = server
    h.node("B", "evaluator", "-r", "__node:=evaluator_b", log_path=str(h.tmp / "ev_b.log"))
    r = subprocess.run(["ip", "netns", "exec", h.ns["B"], CLI, "request", "paper000-global",
                        "--json", "--service-timeout", "30",
                        *sum((["--set", s] for s in ("method=ihm", "de.population=16",
                                                     "de.max_generations=3", "de.seed=3",
                                                     "refinement.candidates=1")), [])],
                       env=h.env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    # no evaluator on host A: every generation was computed on B
    assert out["generations"] == 3 and out["evaluations"] > 16 * 3, out
