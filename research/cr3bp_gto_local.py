"""How far the stored GTO -> L1 halo solution is from a local optimum, and what the spiral
allows (evidence for docs/research-log/cr3bp-halo.md#gto-how-close-to-a-local-optimum-other-seeds-and-what-the-spiral-allows-2026-12-15-third-session).

    python research/cr3bp_gto_local.py line                 # m_f along the costate gradient, ~1 min
    python research/cr3bp_gto_local.py spiral               # tangential spiral vs the halo's E_J
    python research/cr3bp_gto_local.py omega [--rounds 60]  # omega added to chi, NLP, ~6 min

line: from the stored solution (solutions/paper001-gto-l1halo.json, bang-bang re-solved from
its costates), each point tracked (nlp.ChiEvaluator.track) at steps h along the unit costate
gradient in scaled chi (chi range = 1); dm is the measured change, pred the first-order one.
spiral: for several omega, the time at which the spiral law of eq. (42) (maximum thrust
along the synodic velocity) first reaches the arrival halo's Jacobi energy E_J = -C/2, and
the propellant that time burns.
omega: not the paper's method (section 5.4.2 fixes omega after step 1): the GTO orientation
omega becomes a fourth chi variable, within +-half rad of the stored omega; d x0 / d omega by
central differences of the spiral (step 1e-7 rad; GtoToHaloProblem's omega_in_chi mode with
omega_bounds of that box); then the pipeline's trust-box NLP
(optimise_tr, radius 0.005, maxiter 15).

Last line: one JSON object.
"""
import argparse
import dataclasses
import json
import time

import numpy as np

from orbit_opt.cr3bp import spiral, store
from orbit_opt.cr3bp.nlp import ChiEvaluator, optimise_tr
from orbit_opt.cr3bp.resume import gto_problem, unknowns as z_of


def stored():
    rec = store.load("gto-l1halo")
    base = gto_problem(rec, fixed_omega=True)   # chi = (TOF, tau_s, tau_h) at its omega
    chi = np.array([rec["chi"][k] for k in base.chi_names], float)
    return rec, base, chi


def line(a):
    rec, pb, chi = stored()
    m0 = pb.spacecraft.m0_kg
    ev = ChiEvaluator(pb, leg=pb.leg_solver())
    r = ev.leg.bang_bang(*pb.boundary(chi), z_of(rec))
    gs = ev.costate_gradient(chi, r) * (pb.upper() - pb.lower())
    u = gs / np.linalg.norm(gs)
    p0 = ev.add(chi, r)
    rows = []
    for h in (1e-5, 1e-4, 1e-3, 2e-3, 3e-3, 5e-3, 1e-2):
        for sgn in (1, -1):
            rr = ev.track(chi + sgn * h * u * (pb.upper() - pb.lower()), p0)
            dm = (rr.m_f - r.m_f) * m0 if rr.converged else float("nan")
            rows.append(dict(h=sgn * h, converged=bool(rr.converged), dm_kg=dm,
                             pred_kg=sgn * h * float(np.linalg.norm(gs)) * m0,
                             switches=len(rr.switch_times)))
            print(f"h {sgn * h:+.0e}: dm {dm:+.3e} kg, first order {rows[-1]['pred_kg']:+.3e} kg",
                  flush=True)
    best = max((q for q in rows if q["converged"]), key=lambda q: q["dm_kg"])
    return dict(mode="line", m_f_kg=r.m_f * m0, grad_scaled_kg=list(map(float, gs * m0)),
                rows=rows, best_h=best["h"], best_gain_kg=best["dm_kg"])


def spiral_energy(a):
    _, pb, _ = stored()
    C = pb.constants
    e_halo = spiral.ENERGIES["jacobi"](pb.halo2.state(0.0), C.mu)
    out = []
    for om in (pb.omega, 0.078, 1.0, 2.0, 3.0, 4.5, 5.5):
        sp = spiral.propagate(spiral.gto_start_state(pb.rp_lu, pb.ra_lu, om, C.mu),
                              pb.tau_s_bounds[1], C.mu, pb.T, pb.c)
        ts = np.linspace(0.0, pb.tau_s_bounds[1], 18391)
        ej = np.array([spiral.ENERGIES["jacobi"](sp.state(t), C.mu) for t in ts])
        k = int(np.argmax(ej >= e_halo))
        t_h = float(ts[k]) if ej[k] >= e_halo else None
        prop = None if t_h is None else pb.T / pb.c * t_h * 100.0
        out.append(dict(omega=float(om), tau_reach_TU=t_h, propellant_pct=prop,
                        E_J_at_13_39=float(np.interp(13.39, ts, ej))))
        print(f"omega {om:.6f}: E_J reaches the halo's {e_halo:.5f} at "
              f"{t_h if t_h is None else round(t_h, 3)} TU "
              f"({prop if prop is None else round(prop, 3)} % of m0)", flush=True)
    return dict(mode="spiral", E_J_halo=float(e_halo), rows=out)


def omega(a):
    rec, base, chi3 = stored()
    # the product's omega-in-chi mode, in a box of +-half around the stored omega
    om = base.omega
    pb = dataclasses.replace(base, omega=None, omega_in_chi=True,
                             omega_bounds=(om - a.half, om + a.half))
    m0 = pb.spacecraft.m0_kg
    chi = np.r_[chi3, om]
    t0 = time.perf_counter()
    ev = ChiEvaluator(pb, leg=pb.leg_solver())
    r = ev.leg.bang_bang(*pb.boundary(chi), z_of(rec))
    g = ev.costate_gradient(chi, r)
    fd = []
    for s in (1, -1):
        c = chi.copy()
        c[3] += s * 1e-6
        fd.append(ev.leg.bang_bang(*pb.boundary(c), r.z).m_f)
    dmdo_fd = (fd[0] - fd[1]) / 2e-6 * m0
    print(f"start {r.m_f * m0:.6f} kg; d m_f / d omega {g[3] * m0:.6f} kg/rad (costates), "
          f"{dmdo_fd:.6f} (differences)", flush=True)
    o = optimise_tr(ev, ev.add(chi, r), radius=0.005, rounds=a.rounds, maxiter=15)
    gs = o.grad * (pb.upper() - pb.lower()) * m0
    return dict(mode="omega", m_f_start_kg=r.m_f * m0, dmf_domega_kg_per_rad=float(g[3] * m0),
                dmf_domega_fd=float(dmdo_fd), m_f_kg=float(o.res.m_f * m0),
                chi=dict(zip(pb.chi_names, map(float, o.chi))),
                tof_days=float(pb.constants.tu_to_days(o.chi[0])),
                switches=len(o.res.switch_times), nfev=o.nfev, message=o.message,
                grad_scaled_kg=list(map(float, gs)), wall_s=time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=("line", "spiral", "omega"))
    ap.add_argument("--rounds", type=int, default=60)
    ap.add_argument("--half", type=float, default=0.3, help="omega box half-width [rad]")
    a = ap.parse_args()
    t = time.perf_counter()
    out = dict(line=line, spiral=spiral_energy, omega=omega)[a.mode](a)
    out["total_s"] = round(time.perf_counter() - t, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
