"""What one DE manager would do with 16 to 1000 evaluators: a simulation of its dispatch,
calibrated with bench/scale.py's measurements (docs/scale.md).

  python bench/scale_model.py [--scale-json FILE]   (FILE: bench/scale.py's last line)

One batch (a DE generation of `population` rows of t_row CPU seconds each) is cut as the
dispatcher cuts it (dispatch.py: at most one chunk per evaluator that can compute at once, none
with less than min_request_s of work). The manager handles requests one at a time: m_send to
send one, m_recv to take its answer. Each chunk computes on its own core after a one-way
latency, and its answer comes back after another. Then the audit: one round of two requests.
Printed per case: batch time, speed-up over one evaluator, evaluator utilisation and the
manager's busy share. Last line: JSON.
"""
from __future__ import annotations

import argparse
import heapq
import json

MIN_REQUEST_S = 0.02        # dispatch.py's default
# defaults, replaced by a bench/scale.py measurement when given (see calibrate())
M_SEND_S = 1.5e-3           # manager CPU to build and send one request [s]
M_RECV_S = 1.5e-3           # manager CPU to take one answer [s]
LATENCY_S = 0.3e-3          # one way, a LAN [s]
EVALUATOR_FIXED_S = 2e-3    # evaluator CPU per request besides the rows [s]


def batch_time(population: int, t_row: float, evaluators: int, m_send=M_SEND_S, m_recv=M_RECV_S,
               latency=LATENCY_S, fixed=EVALUATOR_FIXED_S) -> tuple[float, int, float]:
    """(wall time of one batch with its audit [s], chunks, manager busy time [s])."""
    k = max(1, min(evaluators, population, int(population * t_row / MIN_REQUEST_S) or 1))
    sizes = [population // k + (1 if i < population % k else 0) for i in range(k)]
    t, busy = 0.0, 0.0
    answers = []                 # (arrival time, ...)
    for rows in sizes:           # sends, one after another
        t += m_send
        busy += m_send
        heapq.heappush(answers, t + latency + fixed + rows * t_row + latency)
    while answers:               # answers taken one at a time, in arrival order
        t = max(t, heapq.heappop(answers)) + m_recv
        busy += m_recv
    # audit: the batch's best row and one row per producer, in two requests (or here)
    audit_rows = 1 + k
    if evaluators > 1:
        t += 2 * (m_send + m_recv) + 2 * latency + fixed + (audit_rows - 1) * t_row
        busy += 2 * (m_send + m_recv)
    else:
        t += audit_rows * t_row
        busy += audit_rows * t_row
    return t, k, busy


def calibrate(scale: dict) -> dict:
    """Per-request manager and evaluator costs from bench/scale.py's one-evaluator run: the
    manager's CPU per request, split evenly between send and answer, and the evaluator's time
    per request beyond its rows' CPU."""
    one = next(r for r in scale["runs"] if r["evaluators"] == 1)
    per_batch = one["manager_s_per_batch"]
    cpu_per_request = one["manager_cpu_s"] / max(1, one["batches"] * one["requests_per_batch"])
    return dict(m_send=cpu_per_request / 2, m_recv=cpu_per_request / 2,
                fixed=max(0.0, per_batch - one["compute_s_per_batch"] - cpu_per_request))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale-json", default=None)
    args = ap.parse_args()
    costs = {}
    if args.scale_json:
        with open(args.scale_json) as fh:
            costs = calibrate(json.loads(fh.read().strip().splitlines()[-1]))
    cases = []
    for label, t_row in (("paper 000 row (0.7 ms)", 0.7e-3), ("50 ms row", 0.05),
                         ("1 s row", 1.0)):
        for population in (64, 1000, 10000):
            t1, _, _ = batch_time(population, t_row, 1, **costs)
            for n in (16, 100, 1000):
                t, k, busy = batch_time(population, t_row, n, **costs)
                cases.append(dict(row=label, population=population, evaluators=n, chunks=k,
                                  batch_s=round(t, 4), speedup=round(t1 / t, 1),
                                  evaluator_use=round(population * t_row / (n * t), 3),
                                  manager_busy=round(busy / t, 3)))
    for c in cases:
        print(json.dumps(c))
    print(json.dumps({"costs": costs or dict(m_send=M_SEND_S, m_recv=M_RECV_S,
                                             fixed=EVALUATOR_FIXED_S),
                      "latency_s": LATENCY_S, "min_request_s": MIN_REQUEST_S, "cases": cases}))


if __name__ == "__main__":
    main()
