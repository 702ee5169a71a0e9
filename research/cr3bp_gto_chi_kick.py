"""GTO -> L1 halo (section 5.5.2) with the perigee kick in chi (GtoToHaloProblem
dv0_in_chi = True): the NLP optimises (TOF, tau_s, tau_h, dv0_km_s, alpha0, delta0) together,
from the stored no-kick solution (solutions/paper001-gto-l1halo.json, its omega) lifted to
the kick mode with dv0 = 0 (the leg's bang-bang re-solved from the stored costates).

    python research/cr3bp_gto_chi_kick.py [--dv0 LO,HI] [--radius R] [--rounds N]
                                          [--maxiter N] [--record PATH]

The NLP is cr3bp/nlp.py optimise_tr (the pipeline's trust-box SLSQP, costate gradients;
radius in scaled chi). Reported: the start's m_f and costate gradient (d m_f / d dv0 per m/s),
the result's m_f, kick, chi, leg solves, SLSQP evaluations, wall time, and
check.check_record of its record. The pipeline with the kick in chi:

    python research/cr3bp_pipeline.py paper001-gto-l1halo \\
        --override definition.dv0_bounds_km_s=0,0.1 --override definition.dv0_in_chi=true

Last line: one JSON object.
"""
import argparse
import dataclasses
import json
import math
import time

import numpy as np

from orbit_opt.verify import cr3bp as check
from orbit_opt.cr3bp import store
from orbit_opt.cr3bp.nlp import ChiEvaluator, optimise_tr
from orbit_opt.cr3bp.resume import gto_problem as problem_of, unknowns as z_of


def lifted(dv0_bounds=(0.0, 0.1)):
    """(problem with the kick in chi, chi with dv0 = 0, its bang-bang LegResult, record)."""
    rec = store.load("gto-l1halo")
    base = problem_of(rec)
    pk = dataclasses.replace(base, dv0_bounds_km_s=tuple(dv0_bounds), dv0_in_chi=True)
    chi = np.r_[[rec["chi"][k] for k in base.chi_names], 0.0, 0.0, 0.0]
    r = pk.leg_solver().bang_bang(*pk.boundary(chi), z_of(rec))
    return pk, chi, r, rec


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dv0", default="0,0.1", help="kick bounds LO,HI [km/s]")
    ap.add_argument("--radius", type=float, default=0.005)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--maxiter", type=int, default=15)
    ap.add_argument("--record", default=None, help="write the result's record here")
    a = ap.parse_args()
    lo, hi = (float(v) for v in a.dv0.split(","))
    t0 = time.perf_counter()
    pk, chi, r, rec = lifted((lo, hi))
    m0 = pk.spacecraft.m0_kg
    if not r.converged:
        print(json.dumps(dict(case="gto-l1halo kick in chi", error="start not converged")))
        return
    ev = ChiEvaluator(pk, leg=pk.leg_solver())
    g0 = ev.costate_gradient(chi, r)
    start = ev.add(chi, r)
    o = optimise_tr(ev, start, radius=a.radius, rounds=a.rounds, maxiter=a.maxiter)
    out = store.build_record(pk, o.chi, o.res)
    why = check.check_record(out)
    if a.record:
        with open(a.record, "w") as f:
            json.dump(out, f)
    dv, al, de = (float(v) for v in o.chi[3:6])
    res = dict(case="gto-l1halo kick in chi", dv0_bounds_km_s=[lo, hi], omega=pk.omega_value,
               radius=a.radius, rounds=a.rounds, maxiter=a.maxiter,
               m_f_start_kg=r.m_f * m0, m_f_stored_kg=rec["m_f_kg"],
               dmf_ddv0_start_kg_per_m_s=float(g0[3] * m0 / 1000.0),
               dmf_dalpha0_start=float(g0[4] * m0), dmf_ddelta0_start=float(g0[5] * m0),
               m_f_kg=float(o.res.m_f * m0), converged=bool(o.res.converged),
               gain_kg=float((o.res.m_f - r.m_f) * m0),
               kick=dict(dv0_m_s=dv * 1000.0, alpha0_deg=math.degrees(al),
                         delta0_deg=math.degrees(de)),
               chi=dict(zip(pk.chi_names, map(float, o.chi))),
               tof_days=float(pk.constants.tu_to_days(o.chi[0]))
               if hasattr(pk.constants, "tu_to_days") else None,
               switches=len(o.res.switch_times), leg_solves=ev.nsolves, nfev=o.nfev,
               nit=o.nit, slsqp_message=o.message,
               grad_end_per_scaled=list(map(float, o.grad * (pk.upper() - pk.lower()) * m0)),
               check_record=why, wall_s=round(time.perf_counter() - t0, 1))
    print(json.dumps(res))


if __name__ == "__main__":
    main()
