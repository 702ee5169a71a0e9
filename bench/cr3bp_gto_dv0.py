"""GTO -> L1 halo (section 5.5.2) with the optional initial kick Delta v0 at the GTO perigee
(sections 5.4.1-5.4.2): step (1), the spiral-phase search, without and with the kick.

    python bench/cr3bp_gto_dv0.py [--dv0 LO,HI] [--tau-max TU] [--energy kepler|jacobi]
                                  [--seed N] [--thrust N]

Without the kick: omega alone (omega_search.search_omega, the catalogue's step 1). With it:
(omega, dv0, alpha0, delta0) jointly (omega_search.search_departure, GtoToHaloProblem with
dv0_bounds_km_s = (LO, HI)). For each: omega, the kick, the end energy after tau_max of
tangential maximum thrust (Kepler by default), the spiral's E_J and geocentric radius at its
end, spirals evaluated and wall time. The final m_f needs the leg + NLP (minutes): run the
pipeline with the kick switched on,

    python bench/cr3bp_pipeline.py paper001-gto-l1halo --override definition.dv0_bounds_km_s=0,0.1

Last line: one JSON object.
"""
import argparse
import json
import math
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src", "orbit_opt_nodes"))

import numpy as np  # noqa: E402

from orbit_opt.cr3bp import spiral  # noqa: E402
from orbit_opt.cr3bp.gto import TAU_MAX_TABLE7, GtoToHaloProblem  # noqa: E402
from orbit_opt.cr3bp.leg import Spacecraft  # noqa: E402


def _end(pb):
    c = pb.constants
    s = spiral.end_state(pb.start_state, pb.tau_max, c.mu, pb.T, pb.c)
    return dict(kepler_energy=spiral.kepler_energy(s, c.mu),
                jacobi_energy=spiral.jacobi_energy(s, c.mu),
                r_earth_km=float(np.linalg.norm(s[:3] + [c.mu, 0, 0]) * c.length_km),
                r_moon_km=float(np.linalg.norm(s[:3] - [1 - c.mu, 0, 0]) * c.length_km),
                m_end_kg=float(s[6] * pb.spacecraft.m0_kg))


def main():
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
