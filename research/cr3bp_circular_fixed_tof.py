"""The stored circular -> L1 halo solution at the paper's TOF: tracked from its own TOF to
TOF_DAYS (default 48.62, Table 5), then the bang-bang trust-box NLP over the other chi
(Omega, i, theta, tau_h) with TOF held there. Prints each stage; the last line is one JSON
object with the result (the record is re-propagated by cr3bp.check).

    python research/cr3bp_circular_fixed_tof.py [TOF_DAYS]          # ~1.5 min
"""
import json
import sys
import time

import numpy as np

from orbit_opt import catalogue
from orbit_opt.cr3bp import store
from orbit_opt.verify.cr3bp import check_record
from orbit_opt.cr3bp.nlp import ChiEvaluator, optimise_tr
from orbit_opt.cr3bp import work as cw


def main():
    tof_d = float(sys.argv[1]) if len(sys.argv) > 1 else 48.62
    p = catalogue.builtin("paper001-circular-l1halo")
    tp, leg = cw.SOLVERS.get(p)
    m0 = tp.spacecraft.m0_kg
    sol = store.load("circular-l1halo")
    names = tp.chi_names
    chi = np.array([sol["chi"][k] for k in names])
    x0, xf, tof = tp.boundary(chi)
    lam0 = np.array(sol["legs"][0]["lambda0"]) / np.r_[[m0] * 6, 1.0]
    ev = ChiEvaluator(tp, leg=leg)
    bb = leg.bang_bang(x0, xf, tof, lam0)
    print("stored re-solved", bb.converged, bb.m_f * m0, len(bb.switch_times), flush=True)
    st = ev.add(chi, bb)
    target = chi.copy()
    target[0] = tp.constants.days_to_tu(tof_d)
    t = time.perf_counter()
    r = ev.track(target, st)
    print(f"tracked to TOF {tof_d} d: {r.converged} {r.m_f * m0 if r.converged else None} "
          f"{len(r.switch_times)} switches {time.perf_counter() - t:.1f}s", flush=True)
    if not r.converged:
        print(json.dumps({"tof_days": tof_d, "tracked": False}))
        return 1
    s2 = ev.add(target, r)
    b = ev.nlp_bounds()
    b[0] = (target[0], target[0])            # TOF held at the target, the scaling stays the box's
    ev.nlp_bounds = lambda: b
    t = time.perf_counter()
    o = optimise_tr(ev, s2, radius=0.005, rounds=60, maxiter=15, halvings=6)
    g = ev.costate_gradient(o.chi, o.res) * (tp.upper() - tp.lower()) * m0
    print(f"NLP at TOF {tof_d} d: {o.res.m_f * m0:.4f} kg, {len(o.res.switch_times)} switches, "
          f"chi {np.round(ev.wrap(o.chi), 5)}, {o.nfev} evals, {time.perf_counter() - t:.1f}s, "
          f"{o.message}; grad/range {np.round(g, 3)}", flush=True)
    rec = store.build_record(tp, ev.wrap(o.chi), o.res)
    print(json.dumps({"tof_days": tof_d, "tracked_m_f_kg": r.m_f * m0,
                      "tracked_switches": len(r.switch_times), "m_f_kg": o.res.m_f * m0,
                      "switches": len(o.res.switch_times),
                      "chi": dict(zip(names, map(float, ev.wrap(o.chi)))),
                      "gradient_per_range_kg": list(map(float, g)), "nlp_evaluations": o.nfev,
                      "message": o.message, "recheck": check_record(rec) or "ok"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
