"""Several "hosts" on one machine: network namespaces on one Ethernet segment.

hostA holds a bridge; every other host is joined to it by a veth pair, or, for the hosts in
`impaired`, by a user-space link that can drop and delay frames (impair.py: works on any
kernel with TUN; some kernels lack netem), so DDS multicast discovery works between all of
them with default settings. A veth host can also lose frames in the kernel, by an nftables
`numgen random` drop rule in its namespace (`drop()`, where `nft` is installed). Traffic stays inside: addresses
only on the veth pairs and the bridge, no default route, nothing bridged to the machine's own
interfaces. `Hosts.close()` kills every process started in them and deletes the namespaces,
whatever happened; `available()` says why namespaces cannot be made here (for a skip).
"""
from __future__ import annotations

import os
import signal
import subprocess
import time

import rosutil


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


def available() -> str | None:
    """None when namespaces work here, else the reason."""
    name = f"oo{os.getpid() % 100000}probe"
    try:
        r = _ip("netns", "add", name, check=False)
    except FileNotFoundError:
        return "no `ip` command"
    if r.returncode:
        return f"`ip netns add` failed: {r.stderr.strip()} (needs root / CAP_NET_ADMIN)"
    _ip("netns", "del", name, check=False)
    return None


def nft_reason() -> str | None:
    """None when nftables drop rules work in a namespace here, else why not."""
    import shutil
    if shutil.which("nft") is None:
        return "no `nft` command (Debian: apt-get install nftables)"
    name = f"oo{os.getpid() % 100000}nft"
    _ip("netns", "add", name, check=False)
    try:
        r = subprocess.run(["ip", "netns", "exec", name, "nft", "add", "table", "inet", "probe"],
                           capture_output=True, text=True)
        return None if r.returncode == 0 else f"nft failed: {r.stderr.strip()}"
    finally:
        _ip("netns", "del", name, check=False)


class Hosts:
    def __init__(self, names=("A", "B"), domain_id: str | None = None, impaired=(), tmp=None,
                 env: dict | None = None):
        self.tag = f"oo{os.getpid() % 100000}"
        self.names = list(names)
        self.ns = {n: f"{self.tag}{n}" for n in names}
        self.domain_id = domain_id or str(150 + os.getpid() % 80)
        self.procs: list[subprocess.Popen] = []
        self.links = {}   # host -> (its interface, hostA's interface)
        self.impaired = set(impaired)
        self.control = {}  # impaired host -> its link's control file
        self.tmp = tmp or "/tmp"
        self.extra_env = dict(env or {})
        try:
            self._build()
        except Exception:
            self.close()
            raise

    def _build(self):
        a = self.ns[self.names[0]]
        for n in self.names:
            _ip("netns", "add", self.ns[n])
            _ip("-n", self.ns[n], "link", "set", "lo", "up")
        _ip("-n", a, "link", "add", "br0", "type", "bridge")
        _ip("-n", a, "addr", "add", "10.77.0.1/24", "dev", "br0")
        _ip("-n", a, "link", "set", "br0", "up")
        _ip("-n", a, "route", "add", "224.0.0.0/4", "dev", "br0")
        for k, n in enumerate(self.names[1:], start=2):
            mine, peer = f"{self.tag}{n}", f"{self.tag}a{n}"
            if n in self.impaired:
                self._relay(n, mine, peer)
            else:
                _ip("link", "add", mine, "type", "veth", "peer", "name", peer)
                _ip("link", "set", mine, "netns", self.ns[n])
                _ip("link", "set", peer, "netns", a)
            _ip("-n", a, "link", "set", peer, "master", "br0")
            _ip("-n", a, "link", "set", peer, "up")
            _ip("-n", self.ns[n], "addr", "add", f"10.77.0.{k}/24", "dev", mine)
            _ip("-n", self.ns[n], "link", "set", mine, "up")
            _ip("-n", self.ns[n], "route", "add", "224.0.0.0/4", "dev", mine)
            self.links[n] = (mine, peer)

    def _relay(self, n, mine, peer):
        import sys
        ctl = os.path.join(str(self.tmp), f"{self.tag}{n}-link.json")
        with open(ctl, "w") as fh:
            fh.write("{}")
        self.control[n] = ctl
        p = subprocess.Popen([sys.executable, os.path.join(os.path.dirname(__file__), "impair.py"),
                              self.ns[self.names[0]], peer, self.ns[n], mine, ctl],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                             start_new_session=True)
        self.procs.append(p)
        line = p.stdout.readline()
        if line.strip() != "ready":
            raise RuntimeError(f"impair.py: {line}{p.stdout.read()}")

    # ---- processes ----------------------------------------------------------------------
    def env(self) -> dict:
        env = rosutil.ros_env({"ROS_DOMAIN_ID": self.domain_id})
        env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)   # discovery across the "hosts"
        env.update(self.extra_env)
        return env

    def popen(self, host: str, argv: list, log_path=None, **kw) -> subprocess.Popen:
        out = open(log_path, "w") if log_path else subprocess.DEVNULL
        p = subprocess.Popen(["ip", "netns", "exec", self.ns[host], *argv], env=self.env(),
                             stdout=kw.pop("stdout", out), stderr=kw.pop("stderr", subprocess.STDOUT),
                             start_new_session=True, **kw)
        self.procs.append(p)
        return p

    def node(self, host: str, exe: str, *ros_args: str, log_path=None) -> subprocess.Popen:
        args = ["--ros-args", *ros_args] if ros_args else []
        return self.popen(host, [os.path.join(rosutil.LIBEXEC, exe), *args], log_path=log_path)

    def kill(self, p: subprocess.Popen, sig=signal.SIGKILL):
        if p.poll() is None:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)

    # ---- faults -------------------------------------------------------------------------
    def link(self, host: str, up: bool):
        _ip("-n", self.ns[host], "link", "set", self.links[host][0], "up" if up else "down")

    def drop(self, host: str, loss: float = 0.0):
        """Each frame in and out of a veth host's link dropped with probability loss, by the
        kernel (nftables `numgen random`, counted); loss 0 removes the rule."""
        ns, dev = self.ns[host], self.links[host][0]
        subprocess.run(["ip", "netns", "exec", ns, "nft", "delete", "table", "inet", "oo_loss"],
                       capture_output=True)
        if loss <= 0:
            return
        pct = int(round(100 * loss))
        rules = (f'table inet oo_loss {{\n'
                 f'  chain in {{ type filter hook input priority 0; iifname "{dev}" '
                 f'numgen random mod 100 < {pct} counter drop; }}\n'
                 f'  chain out {{ type filter hook output priority 0; oifname "{dev}" '
                 f'numgen random mod 100 < {pct} counter drop; }}\n}}\n')
        subprocess.run(["ip", "netns", "exec", ns, "nft", "-f", "-"], input=rules, text=True,
                       check=True, capture_output=True)

    def dropped(self, host: str) -> int:
        """Frames dropped so far on host's link: the relay's count, or the nftables counters."""
        import json
        if host in self.control:
            try:
                with open(self.control[host] + ".stats") as fh:
                    return int(json.load(fh)["dropped"])
            except (OSError, ValueError, KeyError):
                return 0
        r = subprocess.run(["ip", "netns", "exec", self.ns[host], "nft", "-j", "list", "table",
                            "inet", "oo_loss"], capture_output=True, text=True)
        if r.returncode:
            return 0
        return sum(e["counter"]["packets"] for item in json.loads(r.stdout)["nftables"]
                   for e in item.get("rule", {}).get("expr", []) if "counter" in e)

    def impair(self, host: str, loss: float = 0.0, delay_s: float = 0.0):
        """Each frame on host's link dropped with probability loss and delivered delay_s late,
        both directions (the link must be in `impaired`)."""
        import json
        tmp = self.control[host] + ".new"
        with open(tmp, "w") as fh:
            json.dump({"loss": loss, "delay_s": delay_s}, fh)
        os.replace(tmp, self.control[host])
        time.sleep(0.5)     # the relay reads it within 0.2 s

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        end = time.time() + 10
        for p in self.procs:
            try:
                p.wait(max(0.1, end - time.time()))
            except subprocess.TimeoutExpired:
                self.kill(p)
        for n in self.names:
            ns = self.ns[n]
            pids = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True).stdout
            for pid in pids.split():
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (ProcessLookupError, ValueError):
                    pass
            _ip("netns", "del", ns, check=False)
