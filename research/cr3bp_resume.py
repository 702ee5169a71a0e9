"""The CR3BP bang-bang NLP over chi resumed from a stored solution (a longer run than the
pipeline's budget allows), e.g. to see how far from stationary a stored point is.

    .venv/bin/python research/cr3bp_resume.py circular-l1halo [--rounds 60] [--radius 0.005]
                                              [--maxiter 15] [--save]

The stored costates are re-solved by the exact bang-bang Newton at the stored chi first
(m_f must reproduce), then optimise_tr (cr3bp/nlp.py) runs from there. --save stores the
result only if it is better than the stored m_f. --record FILE starts from another record of
the case (e.g. a pipeline run's). Last line: one JSON object.
"""
import argparse
import json
import time

import numpy as np

from cr3bp import make_problem  # research/cr3bp.py (the script's own directory)
from orbit_opt.cr3bp import store
from orbit_opt.cr3bp.nlp import ChiEvaluator, optimise_tr
from orbit_opt.cr3bp.resume import gto_problem
from orbit_opt.cr3bp.work import samples


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--rounds", type=int, default=60)
    ap.add_argument("--radius", type=float, default=0.005)
    ap.add_argument("--maxiter", type=int, default=15)
    ap.add_argument("--save", action="store_true")
    ap.add_argument("--record", default=None,
                    help="start from this record (a file) instead of the stored one")
    a = ap.parse_args()
    stored_m_f = store.load(a.case)["m_f_kg"]
    rec = json.load(open(a.record)) if a.record else store.load(a.case)
    # a GTO record carries its own mode (omega fixed or in chi)
    pb = gto_problem(rec) if rec["departure"]["type"] == "gto" else make_problem(a.case)
    m0 = pb.spacecraft.m0_kg
    chi = np.array([rec["chi"][n] for n in pb.chi_names], float) \
        if isinstance(rec["chi"], dict) else np.array(rec["chi"], float)
    ev = ChiEvaluator(pb, leg=pb.leg_solver() if hasattr(pb, "leg_solver") else None)
    leg0 = rec["legs"][0]
    z = np.array(leg0["lambda0"], float)
    z[:6] /= m0
    x0, xf, tof = pb.boundary(chi)
    t = time.perf_counter()
    r = ev.leg.bang_bang(x0, xf, tof, z)
    out = dict(case=a.case, stored_m_f_kg=rec["m_f_kg"], start_m_f_kg=r.m_f * m0,
               start_converged=r.converged)
    print(f"stored {rec['m_f_kg']:.6f} kg, re-solved {r.m_f * m0:.6f} kg "
          f"(converged {r.converged}), {time.perf_counter() - t:.2f} s", flush=True)
    if not r.converged:
        print(json.dumps(out))
        return
    start = ev.add(chi, r)
    g0 = ev.costate_gradient(chi, r) * (pb.upper() - pb.lower()) * m0
    t = time.perf_counter()
    o = optimise_tr(ev, start, radius=a.radius, rounds=a.rounds, maxiter=a.maxiter)
    g = ev.costate_gradient(o.chi, o.res) * (pb.upper() - pb.lower()) * m0
    out.update(m_f_kg=o.res.m_f * m0, gain_kg=(o.res.m_f - r.m_f) * m0,
               chi=dict(zip(pb.chi_names, map(float, o.chi))),
               tof_days=pb.constants.tu_to_days(o.chi[0]), switches=len(o.res.switch_times),
               grad_scaled_kg_start=list(map(float, g0)), grad_scaled_kg=list(map(float, g)),
               nfev=o.nfev, nit=o.nit, message=o.message, nlp_s=time.perf_counter() - t)
    print(f"NLP: {o.res.m_f * m0:.6f} kg ({out['gain_kg']:+.6f}), {o.nfev} evaluations, "
          f"{out['nlp_s']:.1f} s", flush=True)
    if a.save and o.res.m_f * m0 > max(rec["m_f_kg"], stored_m_f) + 1e-9:
        chi_f = ev.wrap(o.chi)       # a phase the NLP took across its bound, stored inside
        kept = {k: rec[k] for k in ("continuation", "previous") if k in rec}
        new = store.build_record(pb, chi_f, o.res, extra=dict(
            samples=samples(pb, ev.leg, chi_f, o.res), **kept,
            costate_gradient_per_chi=list(map(float, g / ((pb.upper() - pb.lower()) * m0))),
            gradient_scaled_kg=list(map(float, g)),
            pipeline=dict(rec.get("pipeline", {}), resumed=dict(
                from_m_f_kg=rec["m_f_kg"], rounds=a.rounds, radius=a.radius,
                maxiter=a.maxiter, command=f"research/cr3bp_resume.py {a.case}"))))
        out["saved"] = store.save(a.case, new)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
