"""GTO -> L1 halo (section 5.5.2) with the optional initial kick Delta v0 at the GTO perigee
(sections 5.4.1-5.4.2): step (1), the spiral-phase search, without and with the kick.

    python research/cr3bp_gto_dv0.py [--dv0 LO,HI] [--tau-max TU] [--energy kepler|jacobi]
                                     [--seed N] [--thrust N]

Without the kick: omega alone (omega_search.search_omega, the catalogue's step 1). With it:
(omega, dv0, alpha0, delta0) jointly (omega_search.search_departure, GtoToHaloProblem with
dv0_bounds_km_s = (LO, HI)). For each: omega, the kick, the end energy after tau_max of
tangential maximum thrust (Kepler by default), the spiral's E_J and geocentric radius at its
end, spirals evaluated and wall time. The final m_f needs the leg + NLP (minutes): run the
pipeline with the kick switched on,

    python research/cr3bp_pipeline.py paper001-gto-l1halo --override definition.dv0_bounds_km_s=0,0.1

    python research/cr3bp_gto_dv0.py --local

--local: around the stored no-kick solution (solutions/paper001-gto-l1halo.json, omega and
chi fixed, the leg's bang-bang re-solved from its costates): d m_f / d Delta v0 by central
differences (+-1 mm/s) along the perigee velocity, the radial and the normal, and the
continuation in a prograde kick (steps from 1 cm/s, warm-started) until the fixed-chi
bang-bang family stops converging.

Last line: one JSON object.
"""
import argparse
import json
import math
import sys
import time

import numpy as np

from orbit_opt.cr3bp import spiral
from orbit_opt.cr3bp.gto import TAU_MAX_TABLE7, GtoToHaloProblem
from orbit_opt.spacecraft import Spacecraft


def _end(pb):
    c = pb.constants
    s = spiral.end_state(pb.start_state, pb.tau_max, c.mu, pb.T, pb.c)
    return dict(kepler_energy=spiral.kepler_energy(s, c.mu),
                jacobi_energy=spiral.jacobi_energy(s, c.mu),
                r_earth_km=float(np.linalg.norm(s[:3] + [c.mu, 0, 0]) * c.length_km),
                r_moon_km=float(np.linalg.norm(s[:3] - [1 - c.mu, 0, 0]) * c.length_km),
                m_end_kg=float(s[6] * pb.spacecraft.m0_kg))


def local():
    import dataclasses
    from orbit_opt.cr3bp import store
    from orbit_opt.cr3bp.resume import gto_problem as problem_of, unknowns as z_of
    rec = store.load("gto-l1halo")
    base = problem_of(rec)
    chi = np.array([rec["chi"][k] for k in base.chi_names])
    leg = base.leg_solver()
    m0 = base.spacecraft.m0_kg

    def solve(dv, al, de, z):
        pb = dataclasses.replace(base, dv0_bounds_km_s=(0.0, 0.1), dv0_kick=(dv, al, de))
        return leg.bang_bang(*pb.boundary(chi), z)
    t = time.perf_counter()
    z0 = z_of(rec)
    h = 1e-6                                   # km/s
    grad = {}
    for name, (p, m) in dict(tangential=((0, 0), (math.pi, 0)),
                             radial=((math.pi / 2, 0), (-math.pi / 2, 0)),
                             normal=((0, math.pi / 2), (0, -math.pi / 2))).items():
        rp, rm = solve(h, *p, z0), solve(h, *m, z0)
        grad[name] = (rp.m_f - rm.m_f) * m0 / (2 * h * 1000.0) \
            if rp.converged and rm.converged else None      # kg per m/s
    dv, step, z, last = 0.0, 1e-5, z0, None
    while step > 1e-7 and dv < 0.1:
        r = solve(dv + step, 0.0, 0.0, z)
        if r.converged:
            dv, z, last = dv + step, r.z, r
            step = min(step * 1.5, 1e-3)
        else:
            step /= 2
    out = dict(case="gto-l1halo local kick", m_f_no_kick_kg=rec["m_f_kg"],
               dmf_ddv0_kg_per_m_s=grad, prograde_continuation_reached_m_s=dv * 1000.0,
               m_f_there_kg=None if last is None else last.m_f * m0,
               switches_there=None if last is None else len(last.switch_times),
               chi=rec["chi"], omega=rec["departure"]["omega"],
               wall_s=round(time.perf_counter() - t, 2))
    print(json.dumps(out))


def main():
    if "--local" in sys.argv[1:]:
        return local()
    ap = argparse.ArgumentParser()
    ap.add_argument("--dv0", default="0,0.1", help="kick bounds LO,HI [km/s]")
    ap.add_argument("--tau-max", type=float, default=TAU_MAX_TABLE7)
    ap.add_argument("--energy", default="kepler")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--thrust", type=float, default=0.5)
    a = ap.parse_args()
    lo, hi = (float(v) for v in a.dv0.split(","))
    kw = dict(tau_max=a.tau_max, energy=a.energy, omega_seed=a.seed,
              spacecraft=Spacecraft(1000.0, a.thrust, 3000.0))
    off = GtoToHaloProblem(**kw)
    t = time.perf_counter()
    om, e, n, _ = off.omega_search()
    t_off = time.perf_counter() - t
    out_off = dict(omega=om, energy=e, evaluations=n, wall_s=round(t_off, 2), **_end(off))
    print("no kick:", json.dumps(out_off), flush=True)
    on = GtoToHaloProblem(dv0_bounds_km_s=(lo, hi), **kw)
    t = time.perf_counter()
    r = on.departure_search()
    t_on = time.perf_counter() - t
    dv, al, de = on.kick_value
    out_on = dict(omega=r.omega, dv0_km_s=dv, alpha0=al, delta0=de,
                  alpha0_deg=math.degrees(al), delta0_deg=math.degrees(de), energy=r.energy,
                  evaluations=r.evaluations, wall_s=round(t_on, 2), **_end(on))
    print("kick:", json.dumps(out_on), flush=True)
    print(json.dumps(dict(case="gto-l1halo step 1", energy_kind=a.energy, tau_max=a.tau_max,
                          thrust_n=a.thrust, seed=a.seed, dv0_bounds_km_s=[lo, hi],
                          no_kick=out_off, kick=out_on,
                          energy_gain=out_on["energy"] - out_off["energy"])))


if __name__ == "__main__":
    main()
