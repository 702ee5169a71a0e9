"""Paper 001 section 5 CR3BP transfers from the search space: per-stage wall time and m_f.

    .venv/bin/python research/cr3bp.py l1halo-l2halo [--save] [--n-global N] [--thrust N]
    .venv/bin/python research/cr3bp.py gto-l1halo [--save] [--thrust N] [--m0 KG] [--perigee KM]

gto-l1halo (section 5.5.2): stage "omega" is the spiral's omega search (step 1), then the
same stages over chi = (TOF, tau_s, tau_h) with the multiple-shooting leg solver.

Last line: one JSON object (case, m_f_kg, tof_days, chi, switches, stage times, total_s,
verified). --save writes orbit_opt/solutions/paper001-<case>.json.
"""
import argparse
import json
import time

from orbit_opt.cr3bp import gto, store, transfer
from orbit_opt.cr3bp import problem as problems
from orbit_opt.spacecraft import Spacecraft


def make_problem(case, thrust=None, az=None, m0=None, perigee=None):
    if case == "gto-l1halo":
        kw = {}
        if thrust or m0:
            kw["spacecraft"] = Spacecraft(m0 or 1000.0, thrust or 0.5, 3000.0)
        if perigee:
            kw["perigee_altitude_km"] = perigee
        return gto.GtoToHaloProblem(**kw)
    if case == "l1halo-l2halo":
        kw = {}
        if thrust:
            kw["spacecraft"] = Spacecraft(1000.0, thrust, 3000.0)
        if az:
            kw["departure"] = problems.HaloSpec("L1", az)
            kw["arrival"] = problems.HaloSpec("L2", az)
        return problems.HaloToHaloProblem(**kw)
    if case == "circular-l1halo":
        kw = {}
        if thrust:
            kw["spacecraft"] = Spacecraft(1500.0, thrust, 3800.0)
        return problems.CircularToHaloProblem(**kw)
    raise SystemExit(f"unknown case {case!r}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--save", action="store_true")
    ap.add_argument("--n-global", type=int, default=None)
    ap.add_argument("--top-k", type=int, default=None)
    ap.add_argument("--thrust", type=float, default=None)
    ap.add_argument("--az", type=float, default=None)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--m0", type=float, default=None)
    ap.add_argument("--perigee", type=float, default=None)
    ap.add_argument("--bb-rounds", type=int, default=None)
    ap.add_argument("--bb-radius", type=float, default=None)
    ap.add_argument("--out", default=None, help="--save to this path instead")
    a = ap.parse_args()
    t0 = time.perf_counter()
    pb = make_problem(a.case, a.thrust, a.az, a.m0, a.perigee)
    leg = None
    t_omega = None
    if a.case == "gto-l1halo":
        t = time.perf_counter()
        om = pb.omega_search()
        t_omega = time.perf_counter() - t
        print(f"omega: {om[0]:.6f} rad ({pb.energy} energy {om[1]:.6f} after "
              f"{pb.tau_max} TU, {om[2]} spirals), {t_omega:.2f} s", flush=True)
        leg = pb.leg_solver()
    kw = {}
    if a.n_global:
        kw["n_global"] = a.n_global
    if a.top_k:
        kw["top_k"] = a.top_k
    if a.seed is not None:
        kw["seed"] = a.seed
    if a.bb_rounds is not None:
        kw["bb_rounds"] = a.bb_rounds
    if a.bb_radius is not None:
        kw["bb_radius"] = a.bb_radius
    if a.case in ("circular-l1halo", "gto-l1halo"):
        kw["tangential_starts"] = (0.3, 0.5, 0.8)
    if a.case == "gto-l1halo":
        kw.setdefault("n_global", 64)
        kw["util_max"] = 0.5
        kw.setdefault("top_k", 4)
    opts = transfer.PipelineOptions(**kw)
    t_setup = time.perf_counter() - t0
    print(f"setup (halos, problem): {t_setup:.2f} s", flush=True)
    sol = transfer.solve_transfer(pb, opts, log=lambda s: print(s, flush=True), leg=leg)
    total = time.perf_counter() - t0
    m0 = pb.spacecraft.m0_kg
    out = dict(case=a.case, m_f_kg=sol.res.m_f * m0, m_f_frac=sol.res.m_f,
               tof_days=pb.constants.tu_to_days(sol.chi[0]),
               chi=dict(zip(pb.chi_names, map(float, sol.chi))),
               switches=len(sol.res.switch_times), converged=sol.converged,
               residual=sol.res.residual_norm,
               grad_scaled=list(map(float, sol.grad * (pb.upper() - pb.lower()))),
               stages={s[0]: round(s[1], 3) for s in sol.stages}, setup_s=round(t_setup, 3),
               total_s=round(total, 3))
    if t_omega is not None:
        ts = float(sol.chi[1])
        out.update(omega=pb.omega_value, omega_s=round(t_omega, 3), tau_s=ts,
                   tau_h=float(sol.chi[2]), spiral_days=pb.constants.tu_to_days(ts),
                   total_days=pb.constants.tu_to_days(ts + sol.chi[0]),
                   propellant_pct=100.0 * (1.0 - sol.res.m_f))
        out["stages"] = {"omega": round(t_omega, 3), **out["stages"]}
    if a.save:
        rec = store.build_record(pb, sol.chi, sol.res, extra=dict(
            costate_gradient_per_chi=list(map(float, sol.grad)),
            pipeline=dict(n_global=opts.n_global, top_k=opts.top_k, p_nlp=opts.p_nlp,
                          seed=opts.seed, stages={s[0]: s[1] for s in sol.stages})))
        out["saved"] = store.save(a.case, rec, a.out)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
