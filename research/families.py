"""Fixed-time families of extremals through the stored global extremal (paper 000, 1000 N),
compared with the paper's printed transfers, plus a thrust continuation towards 500 N.

  python research/families.py [--step 250] [--tf-end 10000] [--figure DIR]

1000 N: walk t_f down from the stored free-time extremal (t_f 38 948 s) with fixed-time
shooting (continuation.trace_tf); then solve at the paper's printed t_f values exactly and
report x7f there next to the paper's. A fixed-time extremal with a higher x7f at the paper's
own t_f shows that the printed transfer is not the minimum-fuel one for that duration.
500 N: continue the 1000 N family point at t_f = 30 000 s in thrust, then walk t_f up.
Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue, solutions
from orbit_opt.equinoctial import families as continuation, fixed_structure as structured
from _support import ROOT   # research/_support.py

PAPER_1000N = [  # (label, t_f s, x7f, powered arcs) as printed in paper 000
    ("reference (sec. 5.1)", 20294.0, 0.159, None),
    ("global (sec. 5.2)", 29729.0, 0.179, None),
    ("transfer 3 (sec. 5.3)", 19838.0, 0.123, 6),
    ("transfer 4 (sec. 5.3)", 10651.0, 0.0945, 1),
]
PAPER_500N = (42890.0, 0.168, 5)


def nearest(points, tf):
    return min(points, key=lambda p: abs(p.tf_s - tf))


def solve_at(sh, points, tf, accept=1e-9):
    """Fixed-time extremal at tf, started from the nearest family points."""
    for p in sorted(points, key=lambda p: abs(p.tf_s - tf))[:4]:
        pt = sh.solve(p.z, tf, max_nfev=800)
        if pt.residual_norm <= accept:
            return pt
    return None


def point_json(pt):
    e = pt.evaluation
    return {"tf_s": pt.tf_s, "x7f": e.x7f, "H": pt.h, "powered_arcs": e.powered_arcs,
            "residual_norm": pt.residual_norm, "chi": [float(v) for v in pt.chi]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--step", type=float, default=250.0)
    ap.add_argument("--tf-end", type=float, default=10000.0)
    ap.add_argument("--tol", type=float, default=1e-12)
    ap.add_argument("--from-500n", type=float, default=None, metavar="THRUST_N",
                    help="also continue the stored 500 N extremal in thrust to THRUST_N")
    ap.add_argument("--figure", default=os.path.join(ROOT, "docs", "figures",
                                                     "paper000-families"))
    args = ap.parse_args()
    t0 = time.time()
    p = catalogue.builtin("paper000-global")
    rec = solutions.stored(p.name, 1)   # the DE-found extremal (t_f 38 948 s)
    sh = continuation.FixedTimeShooting(p, tol=args.tol)

    def show_s(q, thrust=None):
        e = q.evaluation
        lead = f"T {thrust:7.2f} N  " if thrust is not None else ""
        print(f"{lead}t_f {q.chi[7]:9.1f} s  x7f {e.x7f:.5f}  H {e.h_f:+.3e}  switches "
              f"{q.n_switch}  residual {q.residual_norm:.1e}  event-based J_mod {e.j_mod:.1e}  "
              f"{time.time() - t0:6.1f} s", flush=True)

    def show(pt):
        e = pt.evaluation
        print(f"t_f {pt.tf_s:9.1f} s  x7f {e.x7f:.5f}  H {pt.h:+.3e}  arcs {e.powered_arcs}  "
              f"residual {pt.residual_norm:.1e}  {time.time() - t0:6.1f} s", flush=True)

    fam = continuation.trace_tf(sh, equinoctial_store.chi_of(rec), args.tf_end, args.step, on_point=show)
    print("1000 N family:", fam.stop_reason, flush=True)
    at_paper = []
    for label, tf, x7f, arcs in PAPER_1000N:
        pt = solve_at(sh, fam.points, tf) if min(q.tf_s for q in fam.points) <= tf else None
        row = {"case": label, "paper_tf_s": tf, "paper_x7f": x7f, "paper_powered_arcs": arcs,
               "family": point_json(pt) if pt else None}
        at_paper.append(row)
        if pt:
            print(f"{label}: paper x7f {x7f} at {tf:.0f} s; family x7f {pt.evaluation.x7f:.5f} "
                  f"({pt.evaluation.powered_arcs} arcs, H {pt.h:+.2e}, residual "
                  f"{pt.residual_norm:.1e})", flush=True)
        else:
            print(f"{label}: t_f {tf:.0f} s not reached by the family", flush=True)
    window_end = solve_at(sh, fam.points, 25000.0)

    # 500 N: thrust continuation at t_f = 30 000 s, then t_f upwards
    start = solve_at(sh, fam.points, 30000.0)
    thrust_pts, thrust_stop = continuation.continue_thrust(p, start.chi, 500.0, tol=args.tol)
    print(f"thrust continuation: {thrust_stop}; {len(thrust_pts)} points", flush=True)
    fam500 = None
    if thrust_stop == "reached thrust end":
        p500 = catalogue.builtin("paper000-500N")
        sh500 = continuation.FixedTimeShooting(p500, tol=args.tol)
        fam500 = continuation.trace_tf(sh500, thrust_pts[-1][1].chi, p500.upper[7], args.step,
                                       on_point=show)
        print("500 N family:", fam500.stop_reason, flush=True)

    # structured shooting (switching times as unknowns): smooth through arc births
    print("structured: 500 N fixed-time family by pseudo-arclength in t_f", flush=True)
    p500 = catalogue.builtin("paper000-500N")
    start500 = next(q for q in fam500.points if q.tf_s <= 31500.0) if fam500 else None
    arc500, arc500_stop = ([], "not run") if start500 is None else structured.trace_tf_arclength(
        p500, start500.chi, direction=1.0, max_points=300, tol=args.tol,
        on_point=lambda tf, q: show_s(q))
    print("500 N arclength family:", arc500_stop, flush=True)
    print("structured: free-time extremal continued in thrust from 1000 N", flush=True)
    sh_s = structured.StructuredShooting(p, tol=args.tol)
    u0 = sh_s.solve(structured.structure_from_chi(sh_s, equinoctial_store.chi_of(rec))).u
    thrusts = list(np.geomspace(1000.0, 500.0, 25))
    free_thrust, free_stop = structured.continue_structured(
        lambda T: structured.StructuredShooting(continuation.with_thrust(p, T), tol=args.tol),
        u0, thrusts, on_point=lambda T, q: show_s(q, T))
    print("free-time thrust continuation:", free_stop, flush=True)

    from500 = None
    if args.from_500n:
        p5 = catalogue.builtin("paper000-500N")
        sh5 = structured.StructuredShooting(p5, tol=args.tol)
        u5 = sh5.solve(structured.structure_from_chi(sh5, equinoctial_store.chi_of(
            solutions.stored(p5.name, 2)))).u   # the DE-found 10-burn extremal
        pts5, stop5 = structured.continue_structured(
            lambda T: structured.StructuredShooting(continuation.with_thrust(p5, T), tol=args.tol),
            u5, list(np.geomspace(500.0, args.from_500n, 25)), on_point=lambda T, q: show_s(q, T))
        print("500 N extremal in thrust:", stop5, flush=True)
        from500 = {"stop": stop5, "thrust_range_n": [pts5[0][0], pts5[-1][0]] if pts5 else None,
                   "end": {"x7f": pts5[-1][1].evaluation.x7f, "tf_s": float(pts5[-1][1].chi[7]),
                           "event_based_J_mod": pts5[-1][1].evaluation.j_mod} if pts5 else None}

    if args.figure:
        figure(args.figure, fam, fam500, [q for _, q in arc500],
               [(T, q) for T, q in free_thrust])
    print(json.dumps({
        "family_1000N": {"points": len(fam.points), "stop": fam.stop_reason,
                         "tf_range_s": [fam.points[-1].tf_s, fam.points[0].tf_s],
                         "free_time_extremals": [point_json(q) for q in fam.free_time]},
        "at_paper_tf": at_paper,
        "reference_window_end_25000s": point_json(window_end) if window_end else None,
        "thrust_continuation": {"stop": thrust_stop,
                                "end": point_json(thrust_pts[-1][1]) if thrust_pts else None},
        "family_500N": None if fam500 is None else {
            "points": len(fam500.points), "stop": fam500.stop_reason,
            "tf_range_s": [fam500.points[0].tf_s, fam500.points[-1].tf_s],
            "last": point_json(fam500.points[-1]),
            "free_time_extremals": [point_json(q) for q in fam500.free_time]},
        "paper_500N": {"tf_s": PAPER_500N[0], "x7f": PAPER_500N[1], "powered_arcs": PAPER_500N[2]},
        "structured_500N_arclength": {
            "points": len(arc500), "stop": arc500_stop,
            "tf_range_s": [min(t for t, _ in arc500), max(t for t, _ in arc500)] if arc500 else None,
            "max_switches": max((q.n_switch for _, q in arc500), default=0),
            "H_range": [min(q.evaluation.h_f for _, q in arc500),
                        max(q.evaluation.h_f for _, q in arc500)] if arc500 else None},
        "structured_free_time_thrust": {
            "stop": free_stop, "lowest_thrust_n": free_thrust[-1][0] if free_thrust else None,
            "points": [{"thrust_n": T, "tf_s": float(q.chi[7]), "x7f": q.evaluation.x7f,
                        "residual_norm": q.residual_norm,
                        "event_based_J_mod": q.evaluation.j_mod} for T, q in free_thrust]},
        "from_500N": from500,
        "wall_time_s": time.time() - t0}))


def figure(directory, fam, fam500, arc500=(), free_thrust=()):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(directory, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    tf = [q.tf_s for q in fam.points]
    ax.plot(tf, [q.evaluation.x7f for q in fam.points], "-", color="tab:blue",
            label="fixed-time extremals, 1000 N (this work)")
    ax.plot([fam.points[0].tf_s], [fam.points[0].evaluation.x7f], "o", color="tab:blue",
            label="free-time extremal (H = 0), stored")
    if arc500:
        ax.plot([q.chi[7] for q in arc500], [q.evaluation.x7f for q in arc500], ".",
                color="tab:olive", ms=2, label="500 N, structured, past the fold")
    if free_thrust:
        ax.plot([q.chi[7] for _, q in free_thrust], [q.evaluation.x7f for _, q in free_thrust],
                "-", color="tab:purple",
                label=f"free-time extremals, 1000 N -> {free_thrust[-1][0]:.0f} N")
    if fam500 is not None and fam500.points:
        ax.plot([q.tf_s for q in fam500.points], [q.evaluation.x7f for q in fam500.points], "-",
                color="tab:green", label="fixed-time extremals, 500 N")
        ax.plot([PAPER_500N[0]], [PAPER_500N[1]], "s", color="tab:green", mfc="none",
                label="paper, 500 N")
    for label, t, x, _ in PAPER_1000N:
        ax.plot([t], [x], "x", color="tab:red")
        ax.annotate(label, (t, x), textcoords="offset points", xytext=(4, -10), fontsize=7)
    ax.set_xlabel("t_f [s]")
    ax.set_ylabel("x7f = m_f / m_0")
    ax.set_title("Paper 000 transfer: final mass against transfer time")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = os.path.join(directory, "x7f_vs_tf.png")
    fig.savefig(path, dpi=120)
    print("figure", path, flush=True)


if __name__ == "__main__":
    main()
