"""Scale-out over hosts (issue 25): one DE request with 1 to 16 evaluators spread over three
network-namespace hosts, the graph on a fourth.

  sudo python bench/scale.py [--counts 1,2,4,8,15,16] [--generations 150] [--population 64]
                             [--discovery-server]

Per evaluator count: discovery time (evaluators started -> the manager counts them all
reachable) and the traffic through hostA's bridge meanwhile, the request's wall time, the
manager's CPU time, evaluations/s, and the manager's dispatch counters
(batches, its wall time in them, requests, the evaluators' own compute time), from which the
dispatch overhead per batch follows. Every run must give the same answer as the first (same
parameters, bit for bit). Last line: JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "support"))

import netns
from paths import LOSSY_LINKS_PROFILE, SUPPORT

EVALUATOR_HOSTS = tuple(os.environ.get("SCALE_HOSTS", "BCD"))   # round-robin
# waits on hostA until the manager's /diagnostics counts N evaluators reachable
PROBE = """
import sys, time, rclpy
from diagnostic_msgs.msg import DiagnosticArray
rclpy.init(); node = rclpy.create_node("scale_probe"); n = int(sys.argv[1]); seen = {}
def on(arr):
    for st in arr.status:
        if st.name.endswith("de_manager"):
            seen["n"] = int({kv.key: kv.value for kv in st.values}["evaluators_reachable"])
node.create_subscription(DiagnosticArray, "/diagnostics", on, 10)
end = time.time() + 300
while seen.get("n", -1) < n and time.time() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
print(seen.get("n", -1), flush=True)
"""


def _bridge_bytes(h) -> tuple[int, int]:
    """Bytes and packets through hostA's bridge so far (every frame between the hosts)."""
    def read(name):
        out = subprocess.run(["ip", "netns", "exec", h.ns["A"], "cat",
                              f"/sys/class/net/br0/statistics/{name}"],
                             capture_output=True, text=True, check=True).stdout
        return int(out)
    return read("rx_bytes") + read("tx_bytes"), read("rx_packets") + read("tx_packets")


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_count(n: int, overrides: list[str], profile: str | None, server: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        env = {"FASTRTPS_DEFAULT_PROFILES_FILE": profile} if profile else {}
        if server:
            env["ROS_DISCOVERY_SERVER"] = "10.77.0.1:11811"    # hostA (netns.Hosts)
        h = netns.Hosts(("A", "B", "C", "D"), tmp=tmp, env=env)
        try:
            if server:
                from orbit_opt_nodes import network
                cmd, server_env = network.discovery_server_command()
                h.extra_env["LD_LIBRARY_PATH"] = server_env["LD_LIBRARY_PATH"]
                h.popen("A", cmd, log_path=os.path.join(tmp, "discovery_server.log"))
                time.sleep(0.5)
            nodes = {exe: h.node("A", exe, log_path=os.path.join(tmp, f"{exe}.log"))
                     for exe in ("problem_server", "de_manager", "refiner")}
            time.sleep(3.0)     # the graph is up before the evaluators start
            bytes0, packets0 = _bridge_bytes(h)
            t0 = time.time()
            for k in range(n):
                host = EVALUATOR_HOSTS[k % len(EVALUATOR_HOSTS)]
                h.node(host, "evaluator", "-r", f"__node:=evaluator_{host.lower()}_{k}",
                       log_path=os.path.join(tmp, f"evaluator_{k}.log"))
            probe = h.popen("A", [sys.executable, "-c", PROBE, str(n)], stdout=subprocess.PIPE)
            reached = int(probe.communicate(timeout=320)[0].decode().strip() or -1)
            discovery_s = time.time() - t0
            bytes1, packets1 = _bridge_bytes(h)
            if reached < n:
                raise SystemExit(f"{n} evaluators: only {reached} reachable after 300 s")
            cpu0 = _cpu_s(nodes["de_manager"].pid)
            client = h.popen("A", [sys.executable, os.path.join(SUPPORT, "multihost_client.py"),
                                   "paper000-global", *overrides], stdout=subprocess.PIPE)
            ev = json.loads(client.communicate(timeout=3600)[0].decode().strip().splitlines()[-1])
            manager_cpu_s = _cpu_s(nodes["de_manager"].pid) - cpu0
        finally:
            h.close()
    r, d = ev["result"], ev["dispatch"]
    delta = {k: float(d["last"][k]) - float(d["first"][k])
             for k in ("batches", "batch_s", "requests", "compute_s", "cpu_s", "lost",
                       "audited_rows")}
    b = max(delta["batches"], 1.0)
    return dict(evaluators=n, discovery_s=round(discovery_s, 2),
                discovery_kb=round((bytes1 - bytes0) / 1e3, 1),
                discovery_packets=packets1 - packets0,
                wall_s=round(r["wall_time_s"], 2), manager_cpu_s=round(manager_cpu_s, 2),
                evaluations=r["evaluations"],
                evaluations_per_s=round(r["evaluations"] / r["wall_time_s"], 1),
                batches=int(delta["batches"]), requests_per_batch=round(delta["requests"] / b, 2),
                manager_s_per_batch=round(delta["batch_s"] / b, 4),
                compute_s_per_batch=round(delta["compute_s"] / b, 4),
                cpu_s_per_batch=round(delta["cpu_s"] / b, 4),
                audited_rows=int(delta["audited_rows"]), resends=int(delta["lost"]),
                parameters=r["parameters"], j_mod=r["j_mod"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="1,2,4,8,15,16")
    ap.add_argument("--generations", type=int, default=150)
    ap.add_argument("--population", type=int, default=64)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--discovery-server", action="store_true",
                    help="every node a client of a Fast DDS Discovery Server on hostA")
    ap.add_argument("--fastdds-defaults", action="store_true",
                    help="Fast DDS's defaults instead of the multihost mode's profile")
    args = ap.parse_args()
    reason = netns.available()
    if reason:
        raise SystemExit(f"bench/scale.py: {reason}")
    overrides = ["method=ihm", f"de.population={args.population}",
                 f"de.max_generations={args.generations}", f"de.seed={args.seed}",
                 "refinement.candidates=2"]
    rows = []
    for n in (int(c) for c in args.counts.split(",")):
        row = run_count(n, overrides, None if args.fastdds_defaults else LOSSY_LINKS_PROFILE,
                        args.discovery_server)
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "parameters"}), file=sys.stderr,
              flush=True)
    ref = dict(rows[0])
    for row in rows:
        row["identical_to_first"] = (row.pop("parameters") == ref["parameters"]
                                     and row["j_mod"] == ref["j_mod"]
                                     and row["evaluations"] == ref["evaluations"])
    one = next((r for r in rows if r["evaluators"] == 1), ref)
    print(json.dumps({"request": ["paper000-global", *overrides],
                      "discovery": "server" if args.discovery_server else "simple", "runs": rows,
                      "ratio_to_one": {r["evaluators"]: round(r["wall_s"] / one["wall_s"], 3)
                                       for r in rows}}))


if __name__ == "__main__":
    main()
