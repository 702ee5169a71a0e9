"""Minimum-time extremals of paper 000's transfer, and the min-fuel families that leave them.

  python bench/mintime.py [--thrust 1000|500|100] [--parts mintime,families,10n] [--save]

mintime:  multistart from no initial guess (seed 1) for the free-departure minimum-time
          transfer at --thrust; at 1000 N compare with the paper's transfer 4 (one continuous
          arc, 10651 s, x7f 0.0945). Physics: H is constant along the arc and equals -lambda0.
families: from the shortest min-time extremal, the fixed-time min-fuel family in t_f
          (structured shooting, pseudo-arclength through folds and arc births and deaths)
          up to H = 0; there a free-time structured solve gives a free-time extremal, which
          the event-based evaluator re-checks (--save stores it as the problem's main solution
          when it beats the stored one: paper000-global at 1000 N, paper000-500N, ...). Also
          every branch of the family at the paper's printed t_f values.
10n:      10 N min-time transfer by continuation on the target orbit: a multistart at a
          target 0.2 % of the way along Edelbaum's optimal path, then the path to s = 1 with
          the departure longitude held (free final longitude). Paper: 12.71 d, x7f 0.0666.
Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue, solutions
from orbit_opt.equinoctial import min_time as mintime
from orbit_opt.equinoctial.families import with_thrust
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.equinoctial.fixed_structure import StructuredShooting

PAPER_T4 = (10651.0, 0.0945)
# thrust N -> (problem for the min-time search, family t_f window s, free-time problem,
#              the paper's printed (label, t_f s) at that thrust)
CASES = {
    1000.0: ("paper000-reference", (10000.0, 40000.0), "paper000-global",
             [("transfer 4", 10651.0), ("transfer 3", 19838.0), ("reference", 20294.0),
              ("global", 29729.0)]),
    500.0: ("paper000-500N", (15000.0, 60000.0), "paper000-500N", [("case 1", 42890.0)]),
    100.0: ("paper000-100N", (60000.0, 2.4 * 86400.0), "paper000-100N",
            [("case 2", 1.71 * 86400.0)]),
}
PAPER_10N = (12.71 * 86400.0, 0.0666)


def h_along_arc(sh, z, n=200):
    """H along the min-time arc with lambda7(t_f) = 0 (it should be -lambda0 throughout)."""
    return sh.on_arc(z, -float(sh.propagate(z)[13]), n)[2][0]


def crossings(p, pts, tf_s):
    """Every branch of the family at t_f = tf_s: a fixed-time structured solve from the
    nearer of each bracketing pair of points (x7f and H from that propagation)."""
    out = []
    for (ta, qa), (tb, qb) in zip(pts, pts[1:]):
        if (ta - tf_s) * (tb - tf_s) > 0 or len(qa.u) != len(qb.u):
            continue
        q = qa if abs(ta - tf_s) <= abs(tb - tf_s) else qb
        sh = StructuredShooting(p, 1e-12, free_time=False, tf_s=tf_s)
        r = sh.solve(q.u)
        y_f, _ = sh.propagate(r.u)
        H = float(sh.ev.prop.diagnostics(y_f, throttle=1.0)[0])
        out.append({"x7f": float(y_f[6]), "H": H, "switches": r.n_switch,
                    "residual_norm": r.residual_norm, "violation": r.violation is not None})
    return out


def part_min_time(out, thrust, seed):
    p = with_thrust(catalogue.builtin(CASES[thrust][0]), thrust)
    sh = mintime.MinTimeShooting(p)
    t0 = time.time()
    burn_s = p.spacecraft.initial_mass_kg * p.spacecraft.exhaust_velocity_m_s / thrust
    found = mintime.multistart(sh, (0.3 * burn_s, 0.99 * burn_s), n_solve=20, seed=seed)
    rows = []
    for q in found:
        H = h_along_arc(sh, q.z)
        rows.append({"tf_s": q.tf_s, "x7f": q.x7f, "x6_0_rad": q.x6_0, "lambda0": q.lambda0,
                     "residual_norm": q.residual_norm,
                     "H_plus_lambda0_max": float(np.max(np.abs(H + q.lambda0))),
                     "s_fuel_min": q.s_fuel_min, "s_fuel_min_t_s": q.s_fuel_min_t_s,
                     "min_fuel_extremal": q.is_min_fuel_extremal})
        print(f"min-time {thrust:g} N: t_f {q.tf_s:.1f} s, x7f {q.x7f:.5f}, residual "
              f"{q.residual_norm:.1e}, lambda0 {q.lambda0:.4f}, |H + lambda0| <= "
              f"{rows[-1]['H_plus_lambda0_max']:.1e}, min-fuel S min {q.s_fuel_min:.3f} at "
              f"{q.s_fuel_min_t_s:.0f} s", flush=True)
    out[f"min_time_{thrust:g}N"] = {"seconds": round(time.time() - t0, 1), "extremals": rows}
    if thrust == 1000.0:
        out["min_time_1000N"]["paper_transfer4"] = {"tf_s": PAPER_T4[0], "x7f": PAPER_T4[1]}
    return p, found


def part_families(out, thrust, p, found, save, k=0):
    t0 = time.time()
    _, (lo, hi), free_name, paper_tf = CASES[thrust]
    p = p.with_overrides([f"bounds.tf_s=[{lo!r}, {hi!r}]"])
    log = []

    def on(tf, q):
        log.append((tf, q))
        if len(log) % 25 == 0:
            print(f"  family: t_f {tf:8.1f} s, x7f {q.evaluation.x7f:.5f}, H "
                  f"{q.evaluation.h_f:.2e}, {q.n_switch} switches", flush=True)

    pts, why = mintime.min_fuel_family(p, found[k], on_point=on, max_points=1000)
    if not pts:
        out[f"families_{thrust:g}N"] = {"points": 0, "stop": why}
        print(f"family: no points ({why})", flush=True)
        return
    tfs = np.array([tf for tf, _ in pts])
    folds = [float(tfs[i]) for i in range(1, len(tfs) - 1)
             if (tfs[i] - tfs[i - 1]) * (tfs[i + 1] - tfs[i]) < 0]
    hs = np.array([q.evaluation.h_f for _, q in pts])
    res = {"points": len(pts), "stop": why, "t_f_turning_points_s": folds,
           "H_range": [float(np.nanmin(hs)), float(np.nanmax(hs))],
           "event_based_failures": int(np.sum(~np.isfinite(hs)))}
    # the last stretch before H = 0, where a final coast would be born
    tf_end, q_end = pts[-1]
    res["end"] = {"tf_s": tf_end, "x7f": q_end.evaluation.x7f, "H": q_end.evaluation.h_f}
    at = {}
    for label, tf in paper_tf:
        at[label] = crossings(p, pts, tf)
    res["near_paper_tf"] = at
    if abs(q_end.evaluation.h_f) < 1e-3:
        pg = catalogue.builtin(free_name)
        ft = mintime.free_time_from(pg, tf_end, q_end.u)
        chi = ft.chi.copy()
        chi[6] = (chi[6] + np.pi) % (2 * np.pi) - np.pi
        ev = TransferEvaluator(pg, tol=1e-13)
        e = ev.evaluate(chi)
        res["free_time_extremal"] = {
            "structured_residual": ft.residual_norm, "violation": ft.violation,
            "tf_s": e.tf_s, "x7f": e.x7f, "powered_arcs": e.powered_arcs, "J_mod": e.j_mod,
            "max_residual": float(np.max(np.abs(e.residuals))), "H_f": e.h_f,
            "chi": [float(v) for v in chi]}
        print(f"free-time extremal: t_f {e.tf_s:.1f} s, x7f {e.x7f:.6f}, {e.powered_arcs} "
              f"arcs, J_mod {e.j_mod:.1e} (event-based, tol 1e-13)", flush=True)
        if save:
            best = solutions.stored(free_name)
            if e.j_mod <= 1e-10 and e.x7f > best["x7f"] + 1e-9:
                rec = equinoctial_store.solution_record(pg.name, chi, e, ev.residual_names, 1e-13, extra={
                    "source": f"bench/mintime.py: min-time extremal at {thrust:g} N "
                              "(multistart) -> fixed-time min-fuel family (structured pseudo-arclength) -> "
                              "H = 0 -> free-time structured shooting at tol 1e-13"})
                res["saved"] = equinoctial_store.save_as_main(rec)
    res["seconds"] = round(time.time() - t0, 1)
    out[f"families_{thrust:g}N"] = res
    print(f"family: {len(pts)} points, stop: {why}; t_f turning points {folds}", flush=True)


def part_10n(out, seed, path):
    t0 = time.time()
    p = catalogue.builtin("paper000-10N")
    s0 = 0.002
    sh = mintime.MinTimeShooting(p, target_mee=mintime.target_path(p, s0, path))
    tf_guess = 3000.0 * s0 * 10.9e3 / 10.0
    start = mintime.multistart(sh, (0.5 * tf_guess, 1.5 * tf_guess), n_solve=20, seed=seed)
    if not start:
        out["min_time_10N"] = {"stop": "no start found"}
        return
    q0 = start[0]
    z = sh.fixed_departure_z(q0.z)
    n = [0]

    def on(s, q):
        n[0] += 1
        if n[0] % 10 == 0:
            print(f"  10 N target path s {s:.4f}: t_f {q.tf_s / 86400:.3f} d, x7f {q.x7f:.4f}",
                  flush=True)

    pts, why = mintime.continue_target(p, z, s0, 1.0, x6_0=q0.x6_0, on_point=on, path=path)
    s_end, q = pts[-1]
    fsh = mintime.MinTimeShooting(p, x6_0=q0.x6_0)
    r_min, r_max = fsh.radius_range_km(q.z)
    res = {"path": path, "stop": why, "points": len(pts), "s_end": s_end, "tf_s": q.tf_s,
           "tf_d": q.tf_s / 86400.0, "x7f": q.x7f, "residual_norm": q.residual_norm,
           "lambda0": q.lambda0, "lambda6_0": q.lambda6_0, "x6_0_rad": q.x6_0,
           "revolutions": fsh.revolutions(q.z), "r_min_km": r_min, "r_max_km": r_max,
           "s_fuel_min": q.s_fuel_min, "z": [float(v) for v in q.z],
           "paper": {"tf_d": PAPER_10N[0] / 86400.0, "x7f": PAPER_10N[1]},
           "seconds": round(time.time() - t0, 1)}
    out["min_time_10N"] = res
    print(f"10 N: {why} at s {s_end:.3f}: t_f {q.tf_s / 86400:.3f} d, x7f {q.x7f:.5f}, "
          f"{res['revolutions']:.1f} revolutions, r {r_min:.0f}..{r_max:.0f} km", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--parts", default="mintime,families,10n")
    ap.add_argument("--thrust", type=float, default=1000.0, choices=sorted(CASES))
    ap.add_argument("--start", type=int, default=0, help="which min-time extremal (shortest 0)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--save", action="store_true")
    ap.add_argument("--path", default="edelbaum", choices=["edelbaum", "linear"],
                    help="10 N: intermediate targets along Edelbaum's path or linear in MEE")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    t0 = time.time()
    out = {}
    if parts & {"mintime", "families"}:
        p, found = part_min_time(out, args.thrust, args.seed)
    if "families" in parts and len(found) > args.start:
        part_families(out, args.thrust, p, found, args.save, args.start)
    if "10n" in parts:
        part_10n(out, args.seed, args.path)
    out["seconds"] = round(time.time() - t0, 1)
    print(json.dumps(out, default=float))


if __name__ == "__main__":
    main()
