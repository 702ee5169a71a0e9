"""The dispatcher's verdict on an unanswered request, from heartbeats alone (no ROS graph): a
live, idle evaluator that does not hold a request long after it was sent has lost it (or its
answer), and it is sent again well before the batch timeout; a busy one is waited for."""
import time

import numpy as np
from builtin_interfaces.msg import Time

from orbit_opt_msgs import msg as M
from orbit_opt_nodes import common
from orbit_opt_nodes.dispatch import Dispatcher, _Sent

SVC = common.evaluator_service("evaluator_c")


class _Log:
    def __init__(self):
        self.lines = []

    def warn(self, text):
        self.lines.append(text)

    info = warn


class _Node:
    def __init__(self):
        self.log = _Log()
        self.destroyed = []

    def destroy_client(self, c):
        self.destroyed.append(c)

    def create_subscription(self, *a, **k):
        return None

    def get_logger(self):
        return self.log


def _dispatcher():
    return Dispatcher(_Node(), None, timeout_s=60.0, idle_lost_s=10.0)


def _beat(d, holding, at):
    """A heartbeat received at time `at` (time.time() is what the dispatcher stamps)."""
    real = time.time
    time.time = lambda: at
    try:
        d._on_status(M.EvaluatorStatus(evaluator="evaluator_c", started=Time(sec=1),
                                       holding=list(holding)))
    finally:
        time.time = real


def _sent(key, t_sent):
    e = _Sent(None, SVC, None, key)
    e.t_sent = t_sent
    return e


def test_an_idle_evaluator_not_holding_a_request_gets_it_again_after_the_grace():
    d = _dispatcher()
    d._clients[SVC] = "the old client"
    t0 = 1000.0
    e = _sent("run/7", t0)
    for t in (t0 - 1.0, t0 + 0.5, t0 + 5.0):
        _beat(d, [], t)
    assert d._triage(e, [SVC], 60.0, t0 + 5.0) == "keep"      # within the grace: in transit
    _beat(d, [], t0 + 10.5)
    assert d._triage(e, [SVC], 60.0, t0 + 10.5) == "resend"   # 10.5 s, not 60 s
    assert d.stats["lost"] == 1 and "idle" in d.node.log.lines[-1]
    # sent again on the same client: a new client's endpoints would have to be discovered by
    # the evaluator first, which takes seconds on a lossy link (docs/multihost.md)
    assert d.node.destroyed == [] and d._clients[SVC] == "the old client"


def test_a_busy_evaluator_is_waited_for_until_the_batch_timeout():
    d = _dispatcher()
    t0 = 1000.0
    e = _sent("run/8", t0)
    _beat(d, [], t0 - 1.0)
    for t in range(1, 40):   # computing another request all along (ours queued behind it)
        _beat(d, ["run/other"], t0 + t)
    assert d._triage(e, [SVC], 60.0, t0 + 39.0) == "keep"


def test_a_request_computed_a_moment_ago_is_given_time_for_its_answer():
    d = _dispatcher()
    t0 = 1000.0
    e = _sent("run/9", t0)
    _beat(d, [], t0 - 1.0)
    for t in range(1, 30):   # it held ours for 29 s, then went idle: the answer is on its way
        _beat(d, ["run/9"], t0 + t)
    _beat(d, [], t0 + 35.0)
    assert d._triage(e, [SVC], 60.0, t0 + 35.0) == "keep"
    _beat(d, [], t0 + 39.5)
    assert d._triage(e, [SVC], 60.0, t0 + 39.5) == "resend"   # 10.5 s after it last held it


def _heard(d, name, host, cpus):
    d._on_status(M.EvaluatorStatus(evaluator=name, hostname=host, cpus=cpus, started=Time(sec=1)))
    return common.evaluator_service(name)


def test_requests_are_sized_by_the_cores_that_compute_them_and_by_their_work():
    """Evaluators on one host share its CPUs; a batch is cut into no more chunks than can run
    at once, and, once the rows' CPU cost is known, none with less than min_request_s of work.
    (The values do not depend on the cut: each row's cost depends on that row only.)"""
    d = _dispatcher()
    one_host = [_heard(d, f"ev_{k}", "hostA", 2) for k in range(15)]
    assert d.parallelism(one_host) == 2
    d2 = _dispatcher()
    spread = [_heard(d2, f"ev_{k}", f"host{k % 3}", 4) for k in range(15)]   # 5 per host
    assert d2.parallelism(spread) == 12
    assert d2.parallelism(spread + [_heard(d2, "old", "", 0)]) == 13    # says nothing: one
    rows = np.ones(64, bool)
    assert [len(c) for c in d2._chunks(rows, spread, None, "j_mod")] == [6] * 4 + [5] * 8
    d2._learn_cost("j_mod", 64 * 0.7e-3, 64)        # 0.7 ms of CPU per row: 45 ms a batch
    assert len(d2._chunks(rows, spread, None, "j_mod")) == 2       # 20 ms or more each
    d2._learn_cost("other", 64 * 50e-3, 64)         # 50 ms per row: every core gets work
    assert len(d2._chunks(rows, spread, None, "other")) == 12


def test_audit_rows_go_out_in_few_requests_and_never_to_their_producer():
    """Cheap rows: two requests (each producer's rows in one group, checked outside it);
    costly rows: one request per producer, so that the checks run side by side."""
    d = _dispatcher()
    avoid = np.array(["ev_b", "ev_a", "ev_c", "ev_a", "ev_b", "ev_d"], dtype=object)
    d._learn_cost("j_mod", 1e-4, 1)
    chunks = d._chunks(np.ones(6, bool), [], avoid, "j_mod")
    assert len(chunks) == 2 and sorted(np.concatenate(chunks)) == list(range(6))
    assert not set(avoid[chunks[0]]) & set(avoid[chunks[1]])    # a group never checks itself
    d._learn_cost("slow", 1.0, 1)
    assert len(d._chunks(np.ones(6, bool), [], avoid, "slow")) == 4
