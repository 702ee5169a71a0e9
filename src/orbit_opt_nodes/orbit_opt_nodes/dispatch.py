"""Spreads a DE batch over the reachable evaluators and gathers it back, surviving faults.

Rows are cut into chunks, no more than the evaluators can compute at once (per host, at most
its CPUs) and none with less than `min_request_s` of CPU work once the rows' cost is measured;
each chunk goes to one evaluator's own service. An evaluator is
known by its heartbeats (EvaluatorStatus) and reachable while they arrive and our client of
its service is matched; the ROS graph is not queried: after a link outage longer than the DDS
lease, Fast DDS rediscovers the evaluator's endpoints and its heartbeats flow again, but old
participants never see its node name again (measured), and a Discovery Server client learns
only what it has matched. Faults:
- it was dropped (audit.py): the request goes to another evaluator at once;
- its heartbeats stopped (a link down, a frozen host): a copy goes to another reachable
  evaluator; the first answer wins, so a link that comes back with the answer loses nothing;
- it came back (heartbeats after a gap, or a restart under the same name) and does not hold
  a request sent before that: the request or its answer died with the old connection (DDS
  repairs losses only while a match lasts), so it is sent again at once. Without such a
  break a request is never declared lost: on a lossy link DDS repairs it, only later;
- it is reachable and idle (holding nothing), `idle_lost_s` after we sent a request (or
  after a heartbeat last listed it) with no answer: the request or its answer is lost (a
  fresh-clone run over a 10 % loss link logged 8 requests never held, each waiting out the
  60 s timeout before this rule), so it is sent again;
- no answer within `timeout_s` while it still holds it (slow): a copy goes to the next idle
  evaluator, the slow one keeps computing, the first answer wins.
With no evaluator reachable the run says `waiting_for_evaluators` and resumes as soon as one
is. Each row's cost depends on the row alone, so results are identical whatever the
assignment. Answers are checked (audit.py): a wrong one cannot enter a run.
"""
from __future__ import annotations

import re
import threading
import time

import numpy as np

from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S

from . import audit, common

_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class Cancelled(Exception):
    pass


class BatchRejected(Exception):
    """An evaluator refused the batch as invalid (not a fault: re-sending would not help)."""


def _name_of(service: str) -> str:
    """Evaluator node name of /orbit_opt/evaluators/<name>/<service>."""
    return service.rsplit("/", 2)[-2]


class _Sent:
    """One request in flight."""
    __slots__ = ("fut", "svc", "t_sent", "work", "key", "overdue")

    def __init__(self, fut, svc, work, key):
        self.fut, self.svc, self.t_sent, self.work, self.key = fut, svc, time.time(), work, key
        self.overdue = False


class Dispatcher:
    def __init__(self, node, callback_group, timeout_s: float = 60.0, chunks_per_evaluator: int = 1,
                 stale_s: float = 3.0, lost_after_s: float = 1.0, audit_rows: int = 1,
                 local_rows=None, idle_lost_s: float = 10.0, min_request_s: float = 0.02):
        self.node = node
        self.cbg = callback_group
        self.timeout_s = timeout_s
        self.chunks_per_evaluator = chunks_per_evaluator
        self.stale_s = stale_s              # no heartbeat for this long: unreachable
        self.lost_after_s = lost_after_s    # heard this long after a break, not holding it: lost
        self.idle_lost_s = idle_lost_s      # idle this long after sending/holding it: lost
        self.audit_rows = audit_rows        # random rows checked per evaluator and batch (<0: off)
        # a request carries at least this much CPU work [s], so that its fixed cost (both
        # ends' executors, serialisation, the heartbeats it triggers) stays a small share
        self.min_request_s = min_request_s
        self._row_cpu: dict[str, float] = {}   # kind -> CPU seconds per row (running mean)
        self._host = {}         # evaluator name -> (hostname, cpus)
        self._used = {}         # service -> when it was last sent a request
        self.local_rows = local_rows        # (kind, problem_msg, rows) -> values, the manager's own
        self._clients = {}
        self._lock = threading.Lock()
        self._request_id = 0
        # batches, batch_s: DE batches and the manager's wall time in them (audits included);
        # requests, compute_s, cpu_s: the evaluators' answers, their wall and CPU time
        self.stats = dict(redispatched=0, lost=0, unreachable=0, audited_rows=0, audit_failures=0,
                          batches=0, batch_s=0.0, requests=0, compute_s=0.0, cpu_s=0.0)
        self.banned: dict[str, str] = {}    # evaluator name -> why
        # evaluators that timed out: skipped (while others are reachable) for `suspect_s`
        self.suspect_s = 10.0 * timeout_s
        self._suspect = {}
        self._heard = {}        # evaluator name -> (receive time, holding set, started)
        self._break = {}        # evaluator name -> receive time of its first heartbeat after a break
        self._held_at = {}      # request key -> last time a heartbeat listed it
        # futures and heartbeats wake the dispatch loop instead of a busy poll
        self._wake = threading.Event()
        node.create_subscription(M.EvaluatorStatus, common.STATUS_TOPIC, self._on_status,
                                 common.HEARTBEAT, callback_group=callback_group)

    # ---- who is reachable ---------------------------------------------------------------
    def _on_status(self, msg):
        if not _NODE_NAME.fullmatch(msg.evaluator):   # not a node name: no service to call
            return
        now = time.time()
        started = (msg.started.sec, msg.started.nanosec)
        with self._lock:
            prev = self._heard.get(msg.evaluator)
            if prev is None or now - prev[0] > self.stale_s or prev[2] != started:
                self._break[msg.evaluator] = now
            self._heard[msg.evaluator] = (now, set(msg.holding), started)
            self._host[msg.evaluator] = (msg.hostname, int(msg.cpus))
            for k in msg.holding:
                self._held_at.pop(k, None)   # re-inserted last: the oldest keys come first
                self._held_at[k] = now
            if len(self._held_at) > 100_000:   # keys of long-finished requests
                self._held_at = dict(list(self._held_at.items())[-10_000:])
        self._wake.set()

    def heard(self, name: str) -> tuple[float, set, tuple]:
        with self._lock:
            return self._heard.get(name, (-1e18, set(), None))

    def live_evaluators(self, suffix: str = common.EVALUATE_SERVICE) -> list[str]:
        """Services of the evaluators heard within stale_s and not dropped, whose service our
        client has matched (a request sent before that is delivered to nobody). The list
        comes from the heartbeats, not from a graph query: with a Discovery Server a node
        learns only the endpoints it has matched, and a query over every service of a large
        graph is slow."""
        srv = S.Refine if suffix == common.REFINE_SERVICE else S.EvaluateBatch
        now = time.time()
        with self._lock:
            names = sorted(n for n, (t_heard, _, _) in self._heard.items()
                           if now - t_heard < self.stale_s and n not in self.banned)
        return [s for s in (common.evaluator_service(n, suffix) for n in names)
                if self._client(s, srv).service_is_ready()]

    def _trusted(self, live: list[str]) -> list[str]:
        """The live services not suspected of being slow, least recently used first: when a
        batch needs fewer chunks than there are evaluators, each takes its turn (and each
        one's answers get audited)."""
        now = time.time()
        ok = [s for s in live if now - self._suspect.get(_name_of(s), -1e18) > self.suspect_s]
        return sorted(ok or live, key=lambda s: (self._used.get(s, -1e18), s))

    def _live_or_wait(self, suffix, inflight, cancelled, on_wait, state):
        """Cancel check, then the reachable services; on_wait reports entering and leaving
        the state where none is reachable (work in flight is still watched meanwhile)."""
        if cancelled():
            for e in inflight.values():
                e.fut.cancel()
            raise Cancelled()
        live = self.live_evaluators(suffix)
        if not live and not state["waiting"]:
            state["waiting"] = True
            on_wait(True)
        elif live and state["waiting"]:
            state["waiting"] = False
            on_wait(False)
        return live

    # ---- requests -----------------------------------------------------------------------
    def _client(self, service: str, srv_type=S.EvaluateBatch):
        with self._lock:
            c = self._clients.get(service)
            if c is None:
                c = self.node.create_client(srv_type, service, callback_group=self.cbg)
                self._clients[service] = c
            return c

    def _next_id(self) -> int:
        with self._lock:
            self._request_id += 1
            return self._request_id

    def _call(self, client, request):
        fut = client.call_async(request)
        fut.add_done_callback(lambda _f: self._wake.set())
        return fut

    def _wait(self, timeout=0.05):
        self._wake.wait(timeout)
        self._wake.clear()

    def _triage(self, e: _Sent, live: list[str], timeout_s: float, now: float) -> str:
        """What to do with an unanswered request: "keep", "resend" (drop it, send again) or
        "copy" (keep it, and send a copy elsewhere)."""
        name = _name_of(e.svc)
        if name in self.banned:
            return "resend"
        if e.svc not in live:               # silent: unreachable (gone, or a link down)
            if not e.overdue:
                self.stats["unreachable"] += 1
                return "copy"
            return "keep"
        t_heard, held, _ = self.heard(name)
        t_break = self._break.get(name, -1e18)
        # two heartbeats after the break, so the holding list is the evaluator's present one
        if e.t_sent < t_break and t_heard - t_break >= self.lost_after_s and e.key not in held:
            self.stats["lost"] += 1
            self.node.get_logger().warn(
                f"{e.svc}: request {e.key} sent before its connection broke is not held there; "
                f"sent again")
            return "resend"
        quiet_since = max(e.t_sent, self._held_at.get(e.key, -1e18))
        if not held and t_heard - quiet_since > self.idle_lost_s:
            # idle, not computing it, and no answer long after it was sent or computed
            self.stats["lost"] += 1
            self.node.get_logger().warn(
                f"{e.svc}: request {e.key} unanswered, and the evaluator idle, "
                f"{t_heard - quiet_since:.0f} s after it was sent or last computed; sent again")
            return "resend"
        if now - e.t_sent > timeout_s and e.key not in self._held_at:
            # reachable all along and never computing it: the request never arrived
            self.stats["lost"] += 1
            self.node.get_logger().warn(
                f"{e.svc}: request {e.key} never reached the evaluator in {timeout_s:g} s; "
                f"sent again")
            return "resend"
        if not e.overdue and now - e.t_sent > timeout_s:
            self._suspect[name] = now
            self.node.get_logger().warn(
                f"{e.svc}: no answer to {e.key} after {timeout_s:g} s; a copy goes to the "
                f"next idle evaluator")
            return "copy"
        return "keep"

    def map_refine(self, requests: list, *, timeout_s: float, cancelled=lambda: False,
                   on_wait=lambda waiting: None, accept=None) -> list:
        """Send each Refine request to an idle evaluator's refine service; gather responses.

        Same fault handling as batches. Each job's answer depends on its request only. With
        accept, the answers are read in request order and everything after the first accepted
        one is dropped (None), so what is kept does not depend on which evaluator finished first.
        """
        suffix = common.REFINE_SERVICE
        out = [None] * len(requests)
        todo = list(range(len(requests)))
        inflight: dict[int, _Sent] = {}
        state = {"waiting": False}

        def covered(k):
            return any(e.work == k and not e.overdue for e in inflight.values())

        while any(o is None for o in out):
            live = self._live_or_wait(suffix, inflight, cancelled, on_wait, state)
            busy = {e.svc for e in inflight.values()}
            todo = [k for k in todo if out[k] is None]
            for svc in [s for s in self._trusted(live) if s not in busy]:
                if not todo:
                    break
                k = todo.pop(0)
                rid = self._next_id()
                req = requests[k]
                req.request_id = rid
                inflight[rid] = _Sent(self._call(self._client(svc, S.Refine), req), svc, k,
                                      common.request_key(req.run_id, rid))
            now = time.time()
            for q in list(inflight):
                e = inflight[q]
                k = e.work
                if e.fut.done():
                    del inflight[q]
                    resp = e.fut.result() if e.fut.exception() is None else None
                    if resp is not None and resp.ok:
                        if out[k] is None:   # a late duplicate answer is ignored
                            out[k] = resp
                    elif resp is not None:
                        raise BatchRejected(resp.error)
                    elif out[k] is None and not covered(k):
                        todo.append(k)
                    continue
                action = self._triage(e, live, timeout_s, now)
                if action == "resend":
                    e.fut.cancel()
                    del inflight[q]
                if action in ("resend", "copy"):
                    e.overdue = True
                    self.stats["redispatched"] += 1
                    if out[k] is None and not covered(k) and k not in todo:
                        todo.append(k)
            if accept is not None and _first_accepted(out, accept) is not None:
                first = _first_accepted(out, accept)
                for e in inflight.values():
                    e.fut.cancel()
                return out[:first + 1] + [None] * (len(out) - first - 1)
            self._wait()
        for e in inflight.values():
            e.fut.cancel()
        return out

    def evaluate(self, problem_msg, rows: np.ndarray, *, run_id: str, generation: int,
                 kind: str = "j_mod", cancelled=lambda: False,
                 on_wait=lambda waiting: None) -> np.ndarray:
        """(n, k) outputs of the rows of a kind (registry.ROW_KINDS); j_mod: (n, 1).
        Every batch is audited before it is returned (see audit.py)."""
        rows = np.atleast_2d(np.asarray(rows, float))
        t0 = time.time()
        try:
            return self._evaluate(problem_msg, rows, run_id, generation, kind, cancelled, on_wait)
        finally:
            self.stats["batches"] += 1
            self.stats["batch_s"] += time.time() - t0

    def _evaluate(self, problem_msg, rows, run_id, generation, kind, cancelled, on_wait):
        m = len(rows)
        values = None
        producers = np.full(m, "", dtype=object)
        redo = None
        while True:
            values = self._gather(problem_msg, rows, kind, run_id, generation, cancelled, on_wait,
                                  values, producers, redo)
            if self.audit_rows < 0 or not m:
                return values
            bad = self._audit(problem_msg, rows, kind, values, producers, run_id, generation,
                              cancelled, on_wait)
            if not bad:
                return values
            redo = np.isin(producers, list(bad))
            producers[redo] = ""

    def _gather(self, problem_msg, rows, kind, run_id, generation, cancelled, on_wait,
                values=None, producers=None, redo=None, avoid=None) -> np.ndarray:
        """Fill values for the rows in the mask redo (all rows when values is None). With
        avoid (an evaluator name per row), no row goes to the evaluator it names, and the rows
        that no other reachable evaluator can take are evaluated here."""
        suffix = common.EVALUATE_SERVICE
        n_cols = rows.shape[1]
        m = len(rows)
        if producers is None:
            producers = np.full(m, "", dtype=object)
        pending_rows = np.ones(m, bool) if values is None else np.array(redo, bool)
        todo: list[np.ndarray] = []
        inflight: dict[int, _Sent] = {}
        state = {"waiting": False}

        def pending(idx):
            return bool(pending_rows[idx].all())

        def covered(idx):
            return any(np.array_equal(e.work, idx) and not e.overdue for e in inflight.values())

        def accept(idx, out, who):
            nonlocal values
            if values is None:
                values = np.full((m, out.shape[1]), np.nan)
            values[idx] = out
            producers[idx] = who
            pending_rows[idx] = False

        while True:
            live = self._live_or_wait(suffix, inflight, cancelled, on_wait, state)
            todo = [idx for idx in todo if pending(idx)]
            trusted = self._trusted(live)
            if not todo and not inflight and pending_rows.any():
                todo = self._chunks(pending_rows, trusted, avoid, kind)
            busy = {e.svc for e in inflight.values()}
            idle = [s for s in trusted if s not in busy]
            for idx in list(todo):
                ban = set(avoid[idx].tolist()) if avoid is not None else set()
                if ban and all(_name_of(s) in ban for s in live):
                    todo = [t for t in todo if t is not idx]
                    if len(ban) > 1:      # split by producer: each part has others to go to
                        todo += [idx[avoid[idx] == who] for who in sorted(ban)]
                    else:                 # no other evaluator can check it: the manager does
                        accept(idx, self._local(kind, problem_msg, rows[idx]), "")
                    continue
                svc = next((s for s in idle if _name_of(s) not in ban), None)
                if svc is None:
                    continue
                todo = [t for t in todo if t is not idx]
                idle.remove(svc)
                self._used[svc] = time.time()
                rid = self._next_id()
                req = S.EvaluateBatch.Request()
                req.problem = problem_msg
                req.batch = M.EvaluationBatch(
                    kind=kind, run_id=run_id, generation=generation, batch_id=rid,
                    indices=[int(i) for i in idx], n_params=n_cols,
                    parameters=[float(v) for v in rows[idx].ravel()])
                inflight[rid] = _Sent(self._call(self._client(svc), req), svc, idx,
                                      common.request_key(run_id, rid))
                self.stats["requests"] += 1
                self.node.get_logger().debug(f"batch {inflight[rid].key} sent to {svc}")
            now = time.time()
            for q in list(inflight):
                e = inflight[q]
                idx = e.work
                if e.fut.done():
                    del inflight[q]
                    resp = e.fut.result() if e.fut.exception() is None else None
                    if resp is not None and resp.ok and list(resp.results.indices) == list(idx) \
                            and _name_of(e.svc) not in self.banned:
                        self._suspect.pop(_name_of(e.svc), None)
                        if pending(idx):     # a late duplicate answer is ignored
                            self.stats["compute_s"] += resp.results.compute_s
                            self.stats["cpu_s"] += resp.results.cpu_s
                            self._learn_cost(kind, resp.results.cpu_s, len(idx))
                            accept(idx, _outputs(kind, resp.results, len(idx)), _name_of(e.svc))
                    elif resp is not None and not resp.ok:
                        raise BatchRejected(resp.error)
                    elif pending(idx) and not covered(idx):
                        self.stats["redispatched"] += 1
                        todo.append(idx)
                    continue
                action = self._triage(e, live, self.timeout_s, now)
                if action == "resend":
                    e.fut.cancel()
                    del inflight[q]
                if action in ("resend", "copy"):
                    e.overdue = True
                    self.stats["redispatched"] += 1
                    if pending(idx) and not covered(idx):
                        todo.append(idx)
            if not pending_rows.any():
                for e in inflight.values():
                    e.fut.cancel()
                return values if values is not None else np.zeros((0, 1))
            self._wait()

    def parallelism(self, live: list[str]) -> int:
        """How many of the live evaluators can compute at once: per host, at most its CPUs
        (evaluators on one host share them; an evaluator that does not say counts as one)."""
        per_host: dict[str, list[int]] = {}
        for svc in live:
            host, cpus = self._host.get(_name_of(svc), ("", 0))
            per_host.setdefault(host or _name_of(svc), []).append(cpus)
        return sum(min(len(c), max(c) or len(c)) for c in per_host.values())

    def _chunks(self, pending_rows, live, avoid, kind) -> list[np.ndarray]:
        """The pending rows cut into chunks: one per evaluator that can compute at once (times
        chunks_per_evaluator), but none with less than min_request_s of work once the rows'
        cost is known. With avoid (audits), the producers in groups, the rows of each group a
        chunk for an evaluator outside it: two chunks for cheap rows, more for costly ones."""
        idx = np.flatnonzero(pending_rows)
        t_row = self._row_cpu.get(kind)
        if avoid is not None:
            names = sorted(set(avoid[idx].tolist()))
            want = len(names) if t_row is None else int(len(idx) * t_row / self.min_request_s)
            groups = max(min(2, len(names)), min(len(names), want))
            part = {w: k % groups for k, w in enumerate(names)}
            of = np.array([part[w] for w in avoid[idx]])
            return [idx[of == g] for g in range(groups)]
        cap = max(1, min(len(live), self.parallelism(live)) * self.chunks_per_evaluator)
        if t_row is not None and self.min_request_s > 0:
            cap = min(cap, max(1, int(len(idx) * t_row / self.min_request_s)))
        return [c for c in np.array_split(idx, min(len(idx), cap)) if len(c)]

    def _learn_cost(self, kind, cpu_s: float, rows: int) -> None:
        if rows and cpu_s > 0:
            t = cpu_s / rows
            old = self._row_cpu.get(kind)
            self._row_cpu[kind] = t if old is None else 0.8 * old + 0.2 * t

    # ---- checking answers ---------------------------------------------------------------
    def _audit(self, problem_msg, rows, kind, values, producers, run_id, generation,
               cancelled, on_wait) -> set:
        """Check the selected rows elsewhere, all in one round (each row on an evaluator other
        than its producer, or here); returns the evaluators dropped by this check."""
        sel = audit.select(values[:, 0], producers, generation, max(self.audit_rows, 0))
        if not len(sel):
            return set()
        checker = np.full(len(sel), "", dtype=object)
        theirs = self._gather(problem_msg, rows[sel], kind, run_id, generation, cancelled,
                              on_wait, None, checker, avoid=producers[sel])
        self.stats["audited_rows"] += len(sel)
        wrong = audit.disagree(values[sel], theirs)
        bad = set()
        if wrong.any():
            # settled by the manager's own evaluation
            own = self._local(kind, problem_msg, rows[sel][wrong])
            bad.update(producers[sel][wrong][audit.disagree(values[sel][wrong], own)])
            bad.update(c for c in checker[wrong][audit.disagree(theirs[wrong], own)] if c)
        for who in bad:
            self.stats["audit_failures"] += 1
            self.banned[who] = (f"answers of run {run_id} generation {generation} disagree with "
                                f"the manager's own evaluation")
            self.node.get_logger().error(
                f"evaluator {who!r} dropped: {self.banned[who]}; its rows are evaluated again")
        return bad

    def _local(self, kind, problem_msg, rows) -> np.ndarray:
        return np.asarray(self.local_rows(kind, problem_msg, rows), float).reshape(len(rows), -1)


def _first_accepted(out: list, accept) -> int | None:
    """Index of the first accepted answer once every answer before it is in, else None."""
    for k, resp in enumerate(out):
        if resp is None:
            return None
        if accept(resp):
            return k
    return None


def _outputs(kind: str, results, n_rows: int) -> np.ndarray:
    if kind == "j_mod":
        return np.asarray(results.j_mod, float).reshape(n_rows, 1)
    return np.asarray(results.values, float).reshape(n_rows, int(results.n_values))
