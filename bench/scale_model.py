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
M_BATCH_S = 5e-3            # manager CPU per batch for the DE step itself [s]


def batch_time(population: int, t_row: float, evaluators: int, m_send=M_SEND_S, m_recv=M_RECV_S,
               latency=LATENCY_S, fixed=EVALUATOR_FIXED_S, base=M_BATCH_S) -> tuple[float, int, float]:
    """(wall time of one batch with its audit [s], chunks, manager busy time [s])."""
    k = max(1, min(evaluators, population, int(population * t_row / MIN_REQUEST_S) or 1))
    sizes = [population // k + (1 if i < population % k else 0) for i in range(k)]
    t, busy = base, base         # the DE's own step in the manager
    answers = []                 # (arrival time, ...)
    for rows in sizes:           # sends, one after another
        t += m_send
        busy += m_send
        heapq.heappush(answers, t + latency + fixed + rows * t_row + latency)
    while answers:               # answers taken one at a time, in arrival order
        t = max(t, heapq.heappop(answers)) + m_recv
        busy += m_recv
    # audit: the batch's best row and one row per producer, in groups checked side by side
    # (dispatch.py: two groups for cheap rows, up to one per producer), or here
    audit_rows = 1 + k
    if evaluators > 1:
        groups = max(min(2, k), min(k, int(audit_rows * t_row / MIN_REQUEST_S)))
        largest = -(-audit_rows // groups)
        t += groups * (m_send + m_recv) + 2 * latency + fixed + largest * t_row
        busy += groups * (m_send + m_recv)
    else:
        t += audit_rows * t_row
        busy += audit_rows * t_row
    return t, k, busy


def calibrate(scale: dict) -> dict:
    """Costs from bench/scale.py's runs: the manager's CPU per request from the difference
    between its one-evaluator run (1 request a batch, audits done here) and its largest run
    (4 requests a batch), split evenly between send and answer; what is left of the
    one-evaluator run's manager CPU per batch is the DE step; the evaluator's fixed cost is its
    wall time per request beyond its CPU time."""
    runs = sorted(scale["runs"], key=lambda r: r["evaluators"])
    one, big = runs[0], runs[-1]
    requests = lambda r: r["batches"] * r["requests_per_batch"]   # noqa: E731
    m = (big["manager_cpu_s"] - one["manager_cpu_s"]) / max(1.0, requests(big) - requests(one))
    base = max(0.0, one["manager_cpu_s"] / one["batches"] - m)
    fixed = max(0.0, one["compute_s_per_batch"] - one.get("cpu_s_per_batch",
                                                          one["compute_s_per_batch"]))
    return dict(m_send=m / 2, m_recv=m / 2, base=base, fixed=fixed)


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
                                             fixed=EVALUATOR_FIXED_S, base=M_BATCH_S),
                      "latency_s": LATENCY_S, "min_request_s": MIN_REQUEST_S, "cases": cases}))


if __name__ == "__main__":
    main()
