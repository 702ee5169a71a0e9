"""Paper 001 section 4.1 (two-body Earth -> Mars rendezvous) with the paper's route.

  python research/paper001.py earth-mars [--save] [--no-optimise]
  python research/paper001.py earth-venus [--save] [--no-optimise] [--maxiter N]
  python research/paper001.py earth-apophis-earth [--save] [--no-optimise] [--maxiter N]
  python research/paper001.py gtoc3 [--save] [--no-optimise] [--no-fd] [--maxiter N]
                              [--max-wall S] [--resume [--free NAMES]]
  python research/paper001.py earth-mars-ms          (multiple shooting with 2 free points)
  python research/paper001.py ranking [--n 5]
  python research/paper001.py l1halo-l2halo | circular-l1halo | gto-l1halo
                              [research/cr3bp.py options]

earth-mars: energy-optimal at the paper's energy epochs (4265.75 -> 4719.02 MJD2000, paper
            1287 kg); the full route (energy -> fuel start -> p = 2^1..2^10 -> bang-bang) at the
            paper's fuel epochs (4260.62 -> 4735.1, paper 1295.04 kg), per stage wall time and
            m_f; the costate gradient there against finite differences; the free-epoch NLP
            (SLSQP) from that point. --save stores the optimum as
            solutions/paper001-earth-mars.json.
earth-venus / earth-apophis-earth (sections 4.2, 4.3): the chain route (multiple shooting,
            Table 1 nodes) at the paper's printed chi, per stage wall time and m_f; the
            costate gradient there against central finite differences; the NLP over chi
            (SLSQP, costate gradients) from that point; --save stores the optimum as
            solutions/paper001-<case>.json (with --no-optimise: the route's solution at
            the paper's chi).
gtoc3 (section 4.4): the same at Table 4's chi (r_p at its lower bound: the paper prints
            none), plus node diagnostics (departure multiplier nu: > 0 means |v_inf0| = 0.5
            km/s is an active bound; gravity-assist |v_inf-|, |v_inf+|, turn; mass at
            every node; mission days).
l1halo-l2halo, circular-l1halo, gto-l1halo (section 5, the Earth-Moon CR3BP): research/cr3bp.py
            (from the search space: global energy stage, fuel start, continuation, bang-bang,
            NLP; per-stage wall time and m_f); the pipeline's time for the same cases is
            research/cr3bp_pipeline.py.
ranking:    the energy-optimal m_f as a cheap first-stage model over chi: Spearman rank
            correlation with the fuel-optimal m_f on an n x n grid of (t0, TOF).
Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from orbit_opt.interplanetary.leg_route import energy_mass, energy_solve, solve_leg
from orbit_opt.interplanetary import earth_mars
from orbit_opt.interplanetary.free_epoch import EpochEvaluator, cheap_models, optimise
from orbit_opt.interplanetary import store as solution_io

PAPER_ENERGY = (4265.75, 4719.02, 1287.0)
PAPER_FUEL = (4260.62, 4735.1, 1295.04)


def earth_mars_case(args) -> dict:
    pb = earth_mars()
    out = {"case": "earth-mars"}
    t0, t1, m_paper = PAPER_ENERGY
    t = time.perf_counter()
    lp = pb.leg_problem(t0, t1 - t0)
    e = energy_solve(lp)
    mf = energy_mass(lp, e.z)
    out["energy_at_paper_epochs"] = {"t0": t0, "t1": t1, "m_f_kg": mf, "paper_kg": m_paper,
                                     "converged": e.converged,
                                     "wall_s": time.perf_counter() - t}
    print(f"energy   {t0} -> {t1}: m_f {mf:.3f} kg (paper {m_paper}), "
          f"{time.perf_counter() - t:.2f} s")

    t0, t1, m_paper = PAPER_FUEL
    t = time.perf_counter()
    stages = []

    def on_stage(s):
        stages.append({"stage": s.stage, "p": s.p, "converged": s.converged,
                       "m_f_kg": s.m_f_kg, "residual": s.residual, "wall_s": s.wall_s})
        print(f"  {s.stage:9s} p={s.p!s:7s} conv={s.converged!s:5s} m_f={s.m_f_kg:.4f} kg "
              f"res={s.residual:.1e} {s.wall_s:.3f} s", flush=True)

    print(f"route at the paper's fuel epochs {t0} -> {t1}:")
    sol = solve_leg(pb.leg_problem(t0, t1 - t0), on_stage=on_stage)
    ev = EpochEvaluator(pb)
    ev.last = sol
    from orbit_opt.interplanetary.free_epoch import epoch_gradient
    g = epoch_gradient(pb, t0, t1 - t0, sol)
    h = 0.01
    fd = [(ev.solve(t0 + h, t1 - t0).m_f_kg - ev.solve(t0 - h, t1 - t0).m_f_kg) / (2 * h),
          (ev.solve(t0, t1 - t0 + h).m_f_kg - ev.solve(t0, t1 - t0 - h).m_f_kg) / (2 * h)]
    out["route_at_paper_fuel_epochs"] = {
        "t0": t0, "t1": t1, "m_f_kg": sol.m_f_kg, "paper_kg": m_paper,
        "converged": sol.converged, "switch_times_mjd2000": [t0 + s / 86400 for s in sol.switch_times_s],
        "wall_s": time.perf_counter() - t, "stages": stages,
        "dmf_dt0_kg_day": g[0], "dmf_dtof_kg_day": g[1], "fd_dmf_dt0": fd[0], "fd_dmf_dtof": fd[1]}
    print(f"  m_f {sol.m_f_kg:.4f} kg (paper {m_paper}); dm_f/dt0 {g[0]:+.5f} kg/d "
          f"(FD {fd[0]:+.5f}), dm_f/dTOF {g[1]:+.5f} kg/d (FD {fd[1]:+.5f})")

    if not args.no_optimise:
        t = time.perf_counter()
        res = optimise(pb, t0, t1 - t0, evaluator=ev)
        out["free_epoch_optimum"] = {
            "t0": res.t0_mjd2000, "tof_days": res.tof_days, "t1": res.t0_mjd2000 + res.tof_days,
            "m_f_kg": res.m_f_kg, "gradient_kg_day": list(map(float, res.gradient_kg_day)),
            "nit": res.nit, "evaluations": res.evaluations, "wall_s": time.perf_counter() - t,
            "message": res.message,
            "tof_at_upper_bound": bool(res.tof_days >= pb.tof_bounds_days[0][1] - 1e-9),
            "switch_times_mjd2000": [res.t0_mjd2000 + s / 86400
                                     for s in res.point.solution.switch_times_s]}
        print(f"free epochs (SLSQP): {res.t0_mjd2000:.4f} -> {res.t0_mjd2000 + res.tof_days:.4f} "
              f"(TOF {res.tof_days:.4f} d) m_f {res.m_f_kg:.4f} kg, gradient "
              f"{res.gradient_kg_day[0]:+.2e}, {res.gradient_kg_day[1]:+.2e} kg/d, "
              f"{res.evaluations} solves, {time.perf_counter() - t:.1f} s ({res.message})")
        if args.save:
            rec = solution_io.solution_record(
                pb, res.t0_mjd2000, res.tof_days, res.point.solution,
                extra={"gradient_kg_day": {"dmf_dt0": float(res.gradient_kg_day[0]),
                                           "dmf_dtof": float(res.gradient_kg_day[1])},
                       "tof_bounds_days": list(pb.tof_bounds_days[0]),
                       "note": "free-epoch SLSQP optimum from the paper's fuel epochs; TOF "
                               "may sit on its bound (see gradient)"})
            out["saved"] = solution_io.save(rec)
            print("saved", out["saved"])
    return out


def _stage_printer(stages):
    def on_stage(s):
        stages.append({"stage": s.stage, "p": s.p, "converged": s.converged,
                       "m_f_kg": s.m_f_kg, "residual": s.residual, "wall_s": s.wall_s})
        print(f"  {s.stage:9s} p={s.p!s:7.7s} conv={s.converged!s:5s} m_f={s.m_f_kg:.4f} kg "
              f"res={s.residual:.1e} {s.wall_s:.3f} s", flush=True)
    return on_stage


def _printing_evaluator(pb):
    from orbit_opt.interplanetary import multileg

    class Printing(multileg.ChainEvaluator):
        """Prints every solve (the NLP of a long chain runs for many minutes)."""
        def solve(self, x, warm=True):
            t1 = time.perf_counter()
            s = super().solve(x, warm)
            print(f"  solve {self.evaluations}: chi {np.round(x, 4).tolist()} m_f {s.m_f_kg:.4f} "
                  f"kg conv={s.converged} {time.perf_counter() - t1:.1f} s", flush=True)
            return s

    return Printing(pb)


def resume_case(args) -> dict:
    """--resume: the NLP over chi from the stored record (resume.py: its legs -> unknowns,
    one Newton check), not from the paper's chi; --save replaces the record only if the
    result is better."""
    from orbit_opt.interplanetary import cases as catalogue, multileg, resume
    pb = catalogue.by_name(args.case)
    rec = solution_io.load(pb.name)
    names = multileg.chi_names(pb)
    ev = _printing_evaluator(pb)
    t = time.perf_counter()
    chi, sol = resume.solution(pb, rec, ev.counts)
    wall = time.perf_counter() - t
    out = {"case": args.case, "chi_names": names, "resumed_from": {
        "chi": chi.tolist(), "m_f_kg": sol.m_f_kg, "stored_m_f_kg": rec["m_f_kg"],
        "converged": sol.converged, "residual": sol.residual_norm,
        "switches": len(sol.switch_times_s), "wall_s": wall}}
    print(f"{pb.name}: resumed from the stored record, m_f {sol.m_f_kg:.4f} kg (stored "
          f"{rec['m_f_kg']:.4f}), {len(sol.switch_times_s)} switches, residual "
          f"{sol.residual_norm:.1e}, {wall:.2f} s")
    if not (sol.converged and sol.law == "bang_bang"):
        return out
    ev.last, ev.last_chi = sol, chi.copy()
    t = time.perf_counter()
    free = args.free.split(",") if args.free else None
    res = multileg.optimise(pb, chi, evaluator=ev, maxiter=args.maxiter, max_wall_s=args.max_wall,
                            free=free)
    s = res.solution
    out["free"] = free
    out["nlp_optimum"] = {
        "chi": res.chi.tolist(), "m_f_kg": res.m_f_kg, "gradient_kg_day": res.gradient.tolist(),
        "active_bounds": res.active_bounds, "nit": res.nit, "evaluations": res.evaluations,
        "wall_s": time.perf_counter() - t, "message": res.message, "law": s.law,
        "residual": s.residual_norm, "switches": len(s.switch_times_s),
        "mission_days": multileg.mission_days(pb, res.chi),
        "switch_times_mjd2000": [x / 86400.0 for x in s.switch_times_s]}
    if any(nd.type == "gravity_assist" for nd in pb.nodes):
        out["nlp_optimum"]["nodes"] = node_diagnostics(pb, res.chi, s)
    print(f"NLP (SLSQP) from the record: chi {np.round(res.chi, 4).tolist()} m_f {res.m_f_kg:.4f} "
          f"kg, gradient {np.round(res.gradient, 6).tolist()}, {res.evaluations} solves, "
          f"{time.perf_counter() - t:.1f} s ({res.message})")
    if args.save and s.converged and s.law == "bang_bang" and res.m_f_kg > rec["m_f_kg"]:
        # held components (--free): the costate value where it exists, else null (not 0)
        gc = multileg.costate_time_gradient(pb, res.chi, s)
        grad = {n: (float(x) if free is None or n in free else
                    (float(c) if np.isfinite(c) else None))
                for n, x, c in zip(names, res.gradient, gc)}
        new = multileg.solution_record(pb, res.chi, s, extra={
            "gradient_kg_per_chi_unit": grad,
            "active_bounds": res.active_bounds,
            **{k: rec[k] for k in ("at_paper_chi", "at_start_chi") if k in rec},
            "note": "NLP (SLSQP, costate gradients, exact bang-bang on legs cut to <= 200 d "
                    f"by free points) resumed from the stored record ({rec['m_f_kg']:.4f} kg)"
                    f"{'' if free is None else ' over ' + ', '.join(free) + ' only'}: "
                    f"{res.message}; see gradient and active_bounds"})
        out["saved"] = solution_io.save(new)
        print("saved", out["saved"])
    return out


def multileg_case(args) -> dict:
    from orbit_opt.interplanetary import cases as catalogue, multileg
    if args.resume:
        return resume_case(args)
    pb = catalogue.by_name(args.case)
    paper = catalogue.PAPER_SOLUTIONS[pb.name]
    given = args.chi is not None
    chi = np.array([float(x) for x in args.chi.split(",")] if given else paper["chi"], float)
    names = multileg.chi_names(pb)
    if len(chi) != len(names):
        raise SystemExit(f"--chi: {len(chi)} values for {names}")
    start_key = "at_start_chi" if given else "at_paper_chi"   # the record's key for chi
    out = {"case": args.case, "chi_names": names, "paper_chi": paper["chi"],
           "start_chi": chi.tolist(),
           "paper_m_f_kg": paper["m_f_kg"]}
    print(f"{pb.name}: route at the {'given' if given else 'paper'} chi "
          f"{dict(zip(names, chi.tolist()))}")
    stages = []
    t = time.perf_counter()
    sol = multileg.solve_at(pb, chi, on_stage=_stage_printer(stages))
    wall = time.perf_counter() - t

    ev = _printing_evaluator(pb)
    ev.last, ev.last_chi = sol, chi.copy()
    g = multileg.costate_time_gradient(pb, chi, sol) if sol.converged else None
    t = time.perf_counter()
    gfd = multileg.gradient(pb, chi, sol, ev, fd=True) if sol.converged and not args.no_fd \
        else None
    out["route_at_paper_chi"] = {
        "m_f_kg": sol.m_f_kg, "energy_m_f_kg": sol.energy_m_f_kg, "converged": sol.converged,
        "law": sol.law, "residual": sol.residual_norm, "wall_s": wall, "stages": stages,
        "switch_times_mjd2000": [x / 86400.0 for x in sol.switch_times_s],
        "gradient_costate_kg_day": None if g is None else g.tolist(),
        "gradient_fd_kg_day": None if gfd is None else gfd.tolist(),
        "fd_wall_s": time.perf_counter() - t}
    if sol.converged and any(nd.type == "gravity_assist" for nd in pb.nodes):
        out["route_at_paper_chi"]["nodes"] = node_diagnostics(pb, chi, sol)
    print(f"  m_f {sol.m_f_kg:.4f} kg (paper {paper['m_f_kg']}), energy {sol.energy_m_f_kg:.4f} kg"
          f" (paper {paper.get('energy_m_f_kg', '-')}), {len(sol.switch_times_s)} switches, "
          f"{wall:.2f} s")
    if g is not None and gfd is not None:
        for n, a, b in zip(names, g, gfd):
            print(f"  dm_f/d{n}: costates {a:+.6f}, FD {b:+.6f}")
    if args.no_optimise or not sol.converged:
        if args.save and sol.converged and sol.law == "bang_bang":
            # the route's solution at the paper's chi (when the NLP is not run or not trusted)
            gm = np.where(np.isfinite(g), g, gfd) if gfd is not None else g
            bounds = multileg.chi_bounds(pb)
            active = [n for n, x, (lo, hi) in zip(names, chi, bounds)
                      if abs(x - lo) < 1e-7 * max(1.0, abs(lo)) or abs(x - hi) < 1e-7 * max(1.0, abs(hi))]
            rec = multileg.solution_record(pb, chi, sol, extra={
                "gradient_kg_per_chi_unit": {n: float(x) for n, x in zip(names, gm)},
                "active_bounds": active,
                start_key: {"chi": chi.tolist(), "m_f_kg": sol.m_f_kg,
                            "energy_m_f_kg": sol.energy_m_f_kg},
                "note": "the route at the given chi, not an NLP optimum (the NLP over chi "
                        "lost the bang-bang family: see docs/results/paper001.md); gradient "
                        "from costates, central differences where they do not give it"})
            out["saved"] = solution_io.save(rec)
            print("saved", out["saved"])
        return out
    t = time.perf_counter()
    res = multileg.optimise(pb, chi, evaluator=ev, maxiter=args.maxiter,
                            max_wall_s=args.max_wall)
    s = res.solution
    out["nlp_optimum"] = {
        "chi": res.chi.tolist(), "m_f_kg": res.m_f_kg, "gradient_kg_day": res.gradient.tolist(),
        "active_bounds": res.active_bounds, "nit": res.nit, "evaluations": res.evaluations,
        "wall_s": time.perf_counter() - t, "message": res.message,
        "energy_m_f_kg": s.energy_m_f_kg, "law": s.law, "residual": s.residual_norm,
        "switches": len(s.switch_times_s), "mission_days": multileg.mission_days(pb, res.chi),
        "switch_times_mjd2000": [x / 86400.0 for x in s.switch_times_s]}
    if s.converged and any(nd.type == "gravity_assist" for nd in pb.nodes):
        out["nlp_optimum"]["nodes"] = node_diagnostics(pb, res.chi, s)
    print(f"NLP (SLSQP): chi {np.round(res.chi, 4).tolist()} m_f {res.m_f_kg:.4f} kg, gradient "
          f"{np.round(res.gradient, 6).tolist()} kg/unit, active bounds {res.active_bounds}, "
          f"{res.evaluations} solves, {time.perf_counter() - t:.1f} s ({res.message})")
    if args.save:
        rec = multileg.solution_record(pb, res.chi, s, extra={
            # exactly 0.0 is the NLP's stand-in where the re-solves failed: not known
            "gradient_kg_per_chi_unit": {n: (float(x) if x != 0.0 else None)
                                         for n, x in zip(names, res.gradient)},
            "active_bounds": res.active_bounds,
            start_key: {"chi": chi.tolist(), "m_f_kg": sol.m_f_kg,
                        "energy_m_f_kg": sol.energy_m_f_kg},
            "note": "NLP (SLSQP, costate gradients, exact bang-bang on legs cut to <= 200 d "
                    f"by free points) from {'a given' if given else 'the paper'} "
                    f"chi: {res.message}; see gradient and active_bounds"})
        out["saved"] = solution_io.save(rec)
        print("saved", out["saved"])
    return out


def node_diagnostics(pb, chi, sol) -> dict:
    """Departure nu, gravity-assist v_inf and turn, node masses, mission days (printed)."""
    import math
    from orbit_opt.interplanetary.chain_shooting import MultiShooter
    from orbit_opt.interplanetary import multileg
    cp = multileg.chain_problem(pb, chi)
    ms = MultiShooter(cp, sol.law)
    b0 = ms.block(sol.z, 0)
    d = {"departure_nu": float(b0["nu"][0]) if "nu" in b0 else None,
         "mission_days": multileg.mission_days(pb, chi),
         "mass_at_nodes_kg": [float(sol.legs[0]["x0"][6])] + [float(lg["xf"][6]) for lg in sol.legs],
         "gravity_assists": []}
    for j, nd in enumerate(cp.nodes):
        if nd.type != "gravity_assist":
            continue
        a = sol.legs[j - 1]["xf"][3:6] - np.asarray(nd.v_km_s)
        b = sol.legs[j]["x0"][3:6] - np.asarray(nd.v_km_s)
        turn = math.degrees(math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))
        e = 1.0 + nd.rp_km * (a @ a) / nd.mu_body_km3_s2
        d["gravity_assists"].append({
            "node": j, "rp_km": nd.rp_km, "vinf_in_km_s": float(np.linalg.norm(a)),
            "vinf_out_km_s": float(np.linalg.norm(b)), "turn_deg": turn,
            "turn_at_rp_deg": math.degrees(2.0 * math.asin(1.0 / e))})
    print(f"  nodes: departure nu {d['departure_nu']}, masses "
          f"{np.round(d['mass_at_nodes_kg'], 3).tolist()} kg, mission {d['mission_days']:.2f} d, "
          f"GA {d['gravity_assists']}")
    return d


def earth_mars_ms_case(args) -> dict:
    """Multiple shooting with two free points against single shooting (same epochs)."""
    from dataclasses import replace as _replace
    from orbit_opt.interplanetary import multileg
    from orbit_opt.interplanetary.problem import Node
    base = earth_mars()
    t0, t1, _ = PAPER_FUEL
    pb = _replace(base, nodes=(base.nodes[0], Node("free_point", None), Node("free_point", None),
                               base.nodes[1]),
                  tof_bounds_days=((100.0, 200.0), (100.0, 200.0), (100.0, 200.0)))
    chi = [t0, 150.0, 170.0, t1 - t0 - 320.0]
    t = time.perf_counter()
    ms = multileg.solve_at(pb, chi, energy_init="legwise")
    w_ms = time.perf_counter() - t
    t = time.perf_counter()
    ss = solve_leg(base.leg_problem(t0, t1 - t0))
    w_ss = time.perf_counter() - t
    rel = (ms.m_f_kg - ss.m_f_kg) / ss.m_f_kg
    print(f"multiple shooting {ms.m_f_kg:.9f} kg ({w_ms:.2f} s), single {ss.m_f_kg:.9f} kg "
          f"({w_ss:.2f} s), relative difference {rel:.1e}")
    return {"case": "earth-mars-ms", "m_f_multiple_kg": ms.m_f_kg, "m_f_single_kg": ss.m_f_kg,
            "relative": rel, "wall_multiple_s": w_ms, "wall_single_s": w_ss}


def ranking_case(args) -> dict:
    pb = earth_mars()
    t0s = np.linspace(4180.0, 4300.0, args.n)
    tofs = np.linspace(380.0, 500.0, args.n)
    t = time.perf_counter()
    rep = cheap_models(pb, t0s, tofs)
    print(f"grid {args.n}x{args.n}: Spearman(energy m_f, fuel m_f) = {rep.spearman:.3f}; "
          f"best fuel point {rep.grid[rep.best_fuel_index]} is rank {rep.energy_rank_of_best_fuel} "
          f"by the energy model; energy {rep.wall_energy_s:.1f} s, fuel {rep.wall_fuel_s:.1f} s")
    return {"case": "ranking", "n": args.n, "spearman": rep.spearman,
            "best_fuel": rep.grid[rep.best_fuel_index],
            "energy_rank_of_best_fuel": rep.energy_rank_of_best_fuel,
            "wall_energy_s": rep.wall_energy_s, "wall_fuel_s": rep.wall_fuel_s,
            "energy_m_f_kg": rep.energy_m_f_kg.tolist(), "fuel_m_f_kg": rep.fuel_m_f_kg.tolist(),
            "grid": rep.grid, "wall_s": time.perf_counter() - t}


CR3BP_CASES = ("l1halo-l2halo", "circular-l1halo", "gto-l1halo")


def main():
    if len(sys.argv) > 1 and sys.argv[1] in CR3BP_CASES:
        import cr3bp as cr3bp_bench      # research/cr3bp.py (the script's own directory)
        return cr3bp_bench.main()
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=["earth-mars", "earth-venus", "earth-apophis-earth",
                                     "gtoc3", "earth-mars-ms", "ranking"])
    ap.add_argument("--maxiter", type=int, default=30)
    ap.add_argument("--max-wall", type=float, default=None,
                    help="NLP wall-time budget [s]: then the best exact point so far")
    ap.add_argument("--save", action="store_true")
    ap.add_argument("--free", default=None,
                    help="with --resume: comma-separated chi names the NLP may move")
    ap.add_argument("--resume", action="store_true",
                    help="chains: the NLP from the stored record instead of the paper's chi")
    ap.add_argument("--no-optimise", action="store_true")
    ap.add_argument("--no-fd", action="store_true", help="skip the finite-difference gradient")
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--chi", default=None,
                    help="chains: comma-separated chi to start from instead of the paper's")
    args = ap.parse_args()
    cases = {"earth-mars": earth_mars_case, "ranking": ranking_case,
             "earth-mars-ms": earth_mars_ms_case}
    if args.chi is not None and (args.case in cases or args.resume):
        ap.error("--chi is for the chains' route and NLP from a given chi (not with --resume)")
    out = cases.get(args.case, multileg_case)(args)
    print(json.dumps(out, default=float))


if __name__ == "__main__":
    main()
