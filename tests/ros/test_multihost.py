"""Issue 13: evaluators on other hosts (network namespaces), under link faults, loss and delay,
and a restart; the recorder's log of a multi-host run is complete.

hostA: problem_server, de_manager, refiner, recorder and the client; hostB: the evaluator.
Every run here has a fault-free twin and must give the identical result. With
MULTIHOST_FIGURES=<file> set, the measured figures are appended to that file as JSON lines
(bench/multihost.py does that); the tests assert behaviour only.
"""
import json
import os
import queue
import sys
import threading
import time

import netns
import pytest
import rosutil
from paths import LOSSY_LINKS_PROFILE, SUPPORT
from rosutil import CONT_SHORT

REASON = netns.available()
NFT = netns.nft_reason() if REASON is None else REASON
# frame loss: hostC's user-space link (any kernel with TUN), and, where nftables is installed,
# a kernel drop rule on hostD's veth. The first always runs; the figure names the mechanism.
LOSS_LINKS = [("C", "user-space relay")] + ([("D", "nftables numgen drop")] if NFT is None else [])
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"network namespaces: {REASON}")

# DE only (no candidate gets under the polishing threshold): ~4800 rows, some 8 s on one evaluator
DE_GENERATIONS = 120
DE_RUN = ["method=ihm", "de.population=40", f"de.max_generations={DE_GENERATIONS}", "de.seed=7",
          "refinement.candidates=2"]
# every generation is one round trip to the evaluator
LOSSY_RUN = ["method=ihm", "de.population=40", "de.max_generations=30", "de.seed=7",
             "refinement.candidates=2"]
CLIENT = os.path.join(SUPPORT, "multihost_client.py")
OUTAGE_S = 25.0


def _figure(**kw):
    path = os.environ.get("MULTIHOST_FIGURES")
    if path:
        with open(path, "a") as fh:
            fh.write(json.dumps(kw) + "\n")


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("multihost")
    # hostC's link is the user-space one that can lose and delay frames (no netem here).
    # Every node loads the Fast DDS profile that multihost mode loads (orbit-opt up
    # --network multihost); MULTIHOST_FASTDDS_PROFILE="" runs Fast DDS's defaults instead
    profile = os.environ.get("MULTIHOST_FASTDDS_PROFILE", LOSSY_LINKS_PROFILE)
    h = netns.Hosts(("A", "B", "C") + (("D",) if NFT is None else ()), impaired=("C",), tmp=tmp,
                    env={"FASTRTPS_DEFAULT_PROFILES_FILE": profile} if profile else None)
    h.tmp = tmp
    h.runs = tmp / "runs"
    try:
        h.node("A", "problem_server", log_path=tmp / "problem_server.log")
        h.node("A", "de_manager", "-p", "max_population:=400", log_path=tmp / "de_manager.log")
        h.node("A", "refiner", log_path=tmp / "refiner.log")
        h.node("A", "recorder", "-p", f"output_dir:={h.runs}", log_path=tmp / "recorder.log")
        h.evaluators = {}
        yield h
    finally:
        h.close()


def _evaluator(h, host, name):
    h.evaluators[name] = h.node(host, "evaluator", "-r", f"__node:={name}",
                                log_path=h.tmp / f"{name}.log")


def _stop_evaluators(h):
    for name in list(h.evaluators):
        h.kill(h.evaluators.pop(name), 2)   # SIGINT: a clean leave


class Run:
    """The client in hostA: a request, then its state changes as they are printed."""

    def __init__(self, h, problem, overrides):
        self.p = h.popen("A", [sys.executable, CLIENT, problem, *overrides], stdout=-1,
                         stderr=open(h.tmp / "client.log", "a"), text=True, bufsize=1)
        self.events = []
        self.lines = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.p.stdout:
            self.lines.put(json.loads(line))
        self.lines.put(None)

    def next(self, timeout):
        try:
            ev = self.lines.get(timeout=max(0.01, timeout))
        except queue.Empty:
            raise AssertionError(f"no news from the client for {timeout:.0f} s; last events "
                                 f"{self.events[-5:]}") from None
        if ev is None:
            raise AssertionError("client ended without a result")
        self.events.append(ev)
        return ev

    def until(self, pred, timeout=300.0):
        end = time.time() + timeout
        while True:
            ev = self.next(end - time.time())
            if "result" in ev or "error" in ev or pred(ev):
                return ev

    def result(self):
        ev = self.until(lambda e: False, 900)
        assert "result" in ev, ev
        self.p.wait(30)
        return ev

    def states(self):
        return [e["state"] for e in self.events if "state" in e]


def _same(a, b):
    assert a["parameters"] == b["parameters"]
    for k in ("j_mod", "x7f", "tf_s", "evaluations", "status"):
        assert a[k] == b[k], k


@pytest.fixture(scope="module")
def de_reference(hosts):
    """DE_RUN with its evaluator on hostA: one host."""
    _evaluator(hosts, "A", "evaluator_a")
    try:
        return Run(hosts, "paper000-global", DE_RUN).result()
    finally:
        _stop_evaluators(hosts)


@pytest.fixture
def on_b(hosts):
    _evaluator(hosts, "B", "evaluator_b")
    yield hosts
    _stop_evaluators(hosts)
    hosts.link("B", True)


def test_across_hosts_the_result_is_identical_and_the_log_complete(on_b, de_reference):
    h = on_b
    t0 = time.time()
    run = Run(h, "paper000-global", DE_RUN)
    ev = run.result()
    _same(ev["result"], de_reference["result"])
    _figure(case="across hosts, 0% loss", wall_s=ev["result"]["wall_time_s"],
            one_host_wall_s=de_reference["result"]["wall_time_s"], client_s=time.time() - t0)
    # the recorder on hostA logged every message the client on hostA saw, per topic
    from orbit_opt_nodes.runlog import read_messages
    run_id = next(e["run_id"] for e in run.events if "run_id" in e)
    path = h.runs / f"{run_id}.mcap"
    assert rosutil.wait_until(lambda: _closed(path), 20)
    counts = {}
    for topic, _, msg, _, _ in read_messages(str(path)):
        if topic != "/orbit_opt/problems":
            counts[topic] = counts.get(topic, 0) + 1
    seen_here = {t: counts.get(t, 0) for t in ev["seen"]}
    assert seen_here == ev["seen"] and counts["/orbit_opt/convergence"] == DE_GENERATIONS + 1
    assert counts["/orbit_opt/result"] == 1 and counts["/orbit_opt/trajectory_markers"] == 1


def _closed(path):
    from mcap.reader import make_reader
    try:
        with open(path, "rb") as fh:
            return make_reader(fh).get_summary() is not None
    except Exception:
        return False


def _outage(h, run, when, what):
    """Take hostB's link down once `when(event)`, for OUTAGE_S; returns the restore time."""
    run.until(when)
    h.link("B", False)
    t_down = time.time()
    waiting = run.until(lambda e: e.get("state") == "waiting_for_evaluators", OUTAGE_S + 30)
    assert waiting.get("state") == "waiting_for_evaluators", f"{what}: {run.events[-5:]}"
    time.sleep(max(0.0, t_down + OUTAGE_S - time.time()))
    h.link("B", True)
    return time.time(), waiting["t"] - t_down


def test_link_down_during_de_waits_then_resumes_with_the_same_result(on_b, de_reference):
    h = on_b
    run = Run(h, "paper000-global", DE_RUN)
    t_up, t_to_wait = _outage(h, run, lambda e: e.get("generation", 0) >= 15, "DE")
    back = run.until(lambda e: e.get("state") not in (None, "waiting_for_evaluators"), 120)
    ev = run.result()
    _same(ev["result"], de_reference["result"])
    _figure(case=f"link down {OUTAGE_S:g} s during DE", to_waiting_s=t_to_wait,
            restore_to_resumed_s=back["t"] - t_up, wall_s=ev["result"]["wall_time_s"],
            one_host_wall_s=de_reference["result"]["wall_time_s"])


def _resends(ev) -> int:
    """Requests the manager declared lost and sent again during the client's run."""
    d = ev["dispatch"]
    return int(d["last"]["lost"]) - int(d["first"]["lost"])


@pytest.mark.parametrize("host,how", LOSS_LINKS, ids=[h for h, _ in LOSS_LINKS])
def test_packet_loss_costs_its_repairs_only_and_gives_the_same_result(hosts, host, how):
    """10 % of the frames lost each way on the evaluator's link (as `nft ... numgen random mod
    10 0 drop` or netem loss 10%), against the same link without loss. DDS repairs the losses:
    the manager's re-send stays a guard that rarely fires, and the answer is the same."""
    h = hosts
    _evaluator(h, host, f"evaluator_{host.lower()}")

    def lose(p):
        h.impair(host, loss=p) if host in h.control else h.drop(host, p)

    try:
        clean = Run(h, "paper000-global", LOSSY_RUN).result()
        before = h.dropped(host)
        lose(0.10)
        lossy = Run(h, "paper000-global", LOSSY_RUN).result()
        dropped = h.dropped(host) - before
        _same(lossy["result"], clean["result"])
        _figure(case=f"across hosts, 10% loss ({how})", wall_s=lossy["result"]["wall_time_s"],
                clean_wall_s=clean["result"]["wall_time_s"], resends=_resends(lossy),
                clean_resends=_resends(clean), frames_dropped=dropped)
        assert dropped > 0, f"{how}: no frame was dropped"
        assert _resends(clean) == 0
        assert _resends(lossy) <= 2, lossy["dispatch"]
    finally:
        lose(0.0)
        _stop_evaluators(h)


def test_evaluator_killed_and_restarted_under_its_name_gives_the_same_result(on_b, de_reference):
    h = on_b
    run = Run(h, "paper000-global", DE_RUN)
    run.until(lambda e: e.get("generation", 0) >= 15)
    h.kill(h.evaluators.pop("evaluator_b"))        # SIGKILL: no goodbye on the graph
    time.sleep(1.0)
    _evaluator(h, "B", "evaluator_b")
    ev = run.result()
    _same(ev["result"], de_reference["result"])


def test_link_down_during_family_jobs_waits_then_resumes_with_the_same_result(on_b):
    """The jobs stage (family traces on the evaluators): the lost job is not left to the
    600 s candidate timeout (the manager's default here)."""
    h = on_b
    ref = Run(h, "paper000-reference", CONT_SHORT).result()
    run = Run(h, "paper000-reference", CONT_SHORT)
    t_up, t_to_wait = _outage(h, run, lambda e: e.get("state") == "refining", "jobs")
    back = run.until(lambda e: e.get("state") not in (None, "waiting_for_evaluators"), 120)
    ev = run.result()
    _same(ev["result"], ref["result"])
    _figure(case=f"link down {OUTAGE_S:g} s during family jobs", to_waiting_s=t_to_wait,
            restore_to_resumed_s=back["t"] - t_up, wall_s=ev["result"]["wall_time_s"],
            fault_free_wall_s=ref["result"]["wall_time_s"])
