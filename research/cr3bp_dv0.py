"""Circular -> L1 halo (section 5.5.1) with the initial kick Delta v0 (section 5.4.1),
solved from scratch (nothing reused): energy from lambda = 0, the tangential ACT starts
(k T_max along the velocity, k = 0.3, 0.5, 0.8, as the catalogue's circular case) and
--energy-starts Table 10 samples, then p = 1 -> continuation -> bang-bang, at a given
chi = (TOF, Omega, i, theta, tau_h) (default: the stored solution's) for a few kicks
(dv0 km/s, alpha0, delta0 rad).

    .venv/bin/python research/cr3bp_dv0.py [--kicks 0,0,0 0.02,0,0 ...] [--energy-starts N]
        [--r0 KM] [--base TOF_D,OMEGA,I,THETA,TAU_H]

A cheap setting that converges from scratch: --r0 250000 --base 20,0,0,2,0.35 (the stored
125 000 km chi does not converge at the energy level from these starts: 9.5 revolutions).

One JSON line per kick: energy solutions found, best energy m_f, bang-bang m_f, switches, s.
"""
import argparse
import json
import time

import numpy as np

from orbit_opt.cr3bp import store
from orbit_opt.cr3bp.act import act_to_costates
from orbit_opt.verify.cr3bp import check_record
from orbit_opt.cr3bp.leg import LegSolver, CR3BPRouteOptions
from orbit_opt.cr3bp.problem import CircularToHaloProblem


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--kicks", nargs="+", default=["0,0,0", "0.02,0,0", "0.05,0,0",
                                                   "0.05,1.5708,0"])
    ap.add_argument("--energy-starts", type=int, default=1)
    ap.add_argument("--r0", type=float, default=125000.0)
    ap.add_argument("--base", default=None)
    a = ap.parse_args()
    pb = CircularToHaloProblem(r0_km=a.r0, tof_days=(5.0, 50.0), dv0_bounds_km_s=(0.0, 0.2))
    sol = store.load("circular-l1halo")
    if a.base:
        base = [float(v) for v in a.base.split(",")]
        base[0] = pb.constants.days_to_tu(base[0])
    else:
        base = [sol["chi"][k] for k in ("tof", "Omega", "i", "theta", "tau_h")]
    leg = LegSolver(pb.spacecraft, pb.constants)
    ro = CR3BPRouteOptions(energy_starts=a.energy_starts)
    m0 = pb.spacecraft.m0_kg
    for k in a.kicks:
        chi = np.r_[base, [float(v) for v in k.split(",")]]
        x0, xf, tof = pb.boundary(chi)
        t = time.perf_counter()
        tangential = [act_to_costates([0, 0, 0, 0, k * leg.T, 0], x0, leg.mu, pb.act_origin)
                      for k in (0.3, 0.5, 0.8)]
        es = leg.energy_solutions(x0, xf, tof, ro, pb.act_origin, extra_starts=tangential)
        te = time.perf_counter() - t
        r = leg.solve(x0, xf, tof, ro, pb.act_origin, energy_z=es[0][1]) if es else None
        if r is None:
            print(json.dumps(dict(dv0_km_s=chi[5], energy_solutions=0)), flush=True)
            continue
        ok = r.converged and r.law == "bang_bang"
        out = dict(dv0_km_s=chi[5], alpha0=chi[6], delta0=chi[7], energy_solutions=len(es),
                   energy_m_f_kg=es[0][0] * m0 if es else None, energy_s=round(te, 1),
                   law=r.law, m_f_kg=r.m_f * m0 if ok else None,
                   switches=len(r.switch_times) if ok else None,
                   total_s=round(time.perf_counter() - t, 1),
                   check=check_record(store.build_record(pb, chi, r)) if ok else None,
                   r0_km=a.r0)
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
