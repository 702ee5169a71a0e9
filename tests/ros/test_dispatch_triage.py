"""The dispatcher's verdict on an unanswered request, from heartbeats alone (no ROS graph): a
live, idle evaluator that does not hold a request long after it was sent has lost it (or its
answer), and it is sent again well before the batch timeout; a busy one is waited for."""
import time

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
