"""The parametric NLP over chi on both dynamics, with every solve logged in full precision, so
two versions of the code can be compared digit for digit (shooting/family_nlp.py).

  python research/nlp_share.py cr3bp-start --out START.json
      L1 -> L2 (catalogue paper001-l1halo-l2halo, its defaults): the multistep global stage in
      this process (the same rows and chunks as the pipeline), the candidates' job payloads
      (chi + energy costates) -> START.json. ~30 s.
  python research/nlp_share.py cr3bp-nlp --start START.json [--candidate K] [--rounds N]
                               [--radius R] [--maxiter N] [--stop-gain KG] [--dump LOG.json]
      route_job's route from payload K (fuel start at p = 1, smoothing, exact bang-bang),
      then cr3bp.nlp.optimise_tr from that bang-bang start, as route_job calls it.
  python research/nlp_share.py chain earth-venus [--maxiter N] [--max-wall S] [--dump LOG.json]
      multileg.solve_at at the paper's chi, then multileg.optimise from it.
  --src DIR: import orbit_opt from DIR (e.g. an extracted older src/orbit_opt_nodes): the
      script runs itself again with DIR first on PYTHONPATH.
LOG.json: every Newton solve (its chi / boundary and initial guess, its m_f and converged
flag) in order, and the result; two logs are identical iff the iterates are. Last line: one
JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np


def _f(a):
    return [float(x) for x in np.ravel(a)]


def cr3bp_start(a) -> dict:
    from orbit_opt import catalogue
    from orbit_opt.strategies.base import LocalPipeline
    from orbit_opt.strategies.multistep import MultiStepStrategy
    p = catalogue.builtin("paper001-l1halo-l2halo")
    got = {}

    class Capture(LocalPipeline):
        def jobs(self, kind, payloads, accept=None):
            got["payloads"] = [np.asarray(q, float) for q in payloads]
            return [None] * len(payloads)

    t = time.perf_counter()
    MultiStepStrategy(p).run(Capture(p))
    out = {"problem": p.name, "payloads": [_f(q) for q in got["payloads"]],
           "global_s": time.perf_counter() - t}
    with open(a.out, "w") as fh:
        json.dump(out, fh, indent=1)
    return out


def cr3bp_nlp(a) -> dict:
    from orbit_opt import catalogue
    from orbit_opt.cr3bp.leg import CR3BPRouteOptions
    from orbit_opt.cr3bp import nlp
    from orbit_opt.cr3bp.work import P_NLP_START, SOLVERS, n_chi
    p = catalogue.builtin("paper001-l1halo-l2halo")
    with open(a.start) as fh:
        params = np.array(json.load(fh)["payloads"][a.candidate], float)
    tp, leg = SOLVERS.get(p)
    k = n_chi(p)
    chi0, ze = params[:k], params[k:]
    x0, xf, tof = tp.boundary(chi0)
    ro = CR3BPRouteOptions()
    t = time.perf_counter()
    z1 = leg.fuel_from_energy(x0, xf, tof, ze, ro)
    if z1 is None:
        return {"candidate": a.candidate, "error": "fuel start at p = 1 did not converge"}
    z, pr = leg.continuation(x0, xf, tof, z1, P_NLP_START, ro, [])
    bb = leg.bang_bang(x0, xf, tof, z)
    route_s = time.perf_counter() - t
    m0 = tp.spacecraft.m0_kg
    log = []

    class Logging(nlp.ChiEvaluator):
        def solve_at(self, x0, xf, tof, z0):
            r = super().solve_at(x0, xf, tof, z0)
            log.append({"x0": _f(x0), "tof": float(tof), "z0": _f(z0), "m_f": float(r.m_f),
                        "converged": bool(r.converged)})
            return r

    ev = Logging(tp, leg=leg)
    start = nlp.Point(chi0.copy(), bb)
    ev.archive.append(start)
    s = p.search
    kw = dict(radius=a.radius if a.radius is not None else s.nlp_radius,
              rounds=a.rounds if a.rounds is not None else s.nlp_rounds,
              maxiter=a.maxiter if a.maxiter is not None else s.nlp_iterations)
    if a.stop_gain is not None:
        kw["stop_gain"] = a.stop_gain / m0
    if a.halvings is not None:
        kw["halvings"] = a.halvings
    if a.stop_failed is not None:
        kw["stop_failed"] = a.stop_failed
    t = time.perf_counter()
    o = nlp.optimise_tr(ev, start, **kw)
    wall = time.perf_counter() - t
    out = {"case": "l1halo-l2halo", "candidate": a.candidate, "options": kw,
           "start_m_f_kg": float(bb.m_f * m0), "start_chi": _f(chi0), "route_s": route_s,
           "m_f_kg": float(o.res.m_f * m0), "m_f_repr": repr(float(o.res.m_f)),
           "chi": _f(o.chi), "chi_repr": [repr(float(x)) for x in o.chi],
           "grad_scaled_kg": _f(o.grad * (tp.upper() - tp.lower()) * m0),
           "nfev": o.nfev, "nit": o.nit, "solves": len(log), "message": o.message,
           "nlp_s": wall, "rounds_run": getattr(o, "rounds", None)}
    print(f"start {out['start_m_f_kg']:.4f} kg -> {out['m_f_kg']:.6f} kg, nfev {o.nfev}, "
          f"solves {len(log)}, {wall:.1f} s ({o.message})", flush=True)
    if a.dump:
        with open(a.dump, "w") as fh:
            json.dump({"result": {k: v for k, v in out.items() if k not in ("nlp_s", "route_s")},
                       "solves": log, "history": [[_f(c), float(m)] for c, m in o.history]},
                      fh)
    return out


def chain(a) -> dict:
    from orbit_opt.interplanetary import cases as catalogue, multileg
    pb = catalogue.by_name(a.case)
    chi = np.array(catalogue.PAPER_SOLUTIONS[pb.name]["chi"], float)
    log = []

    class Logging(multileg.ChainEvaluator):
        def _warm(self, c, z0):
            s = super()._warm(c, z0)
            log.append({"chi": _f(c), "z0": _f(z0), "m_f": None if s is None else float(s.m_f_kg)})
            return s

    t = time.perf_counter()
    sol = multileg.solve_at(pb, chi)
    route_s = time.perf_counter() - t
    ev = Logging(pb)
    ev.last, ev.last_chi = sol, chi.copy()
    t = time.perf_counter()
    res = multileg.optimise(pb, chi, evaluator=ev, maxiter=a.maxiter, max_wall_s=a.max_wall)
    wall = time.perf_counter() - t
    out = {"case": a.case, "start_m_f_kg": float(sol.m_f_kg), "route_s": route_s,
           "m_f_kg": float(res.m_f_kg), "m_f_repr": repr(float(res.m_f_kg)),
           "chi": _f(res.chi), "chi_repr": [repr(float(x)) for x in res.chi],
           "gradient": _f(res.gradient), "nit": res.nit, "evaluations": res.evaluations,
           "warm_solves": len(log), "message": res.message, "active": res.active_bounds,
           "nlp_s": wall}
    print(f"{a.case}: {out['start_m_f_kg']:.4f} -> {out['m_f_kg']:.6f} kg, nit {res.nit}, "
          f"{res.evaluations} evaluations, {len(log)} warm solves, {wall:.1f} s ({res.message})",
          flush=True)
    if a.dump:
        with open(a.dump, "w") as fh:
            json.dump({"result": {k: v for k, v in out.items() if k not in ("nlp_s", "route_s")},
                       "warm": log, "history": [[_f(c), float(m), bool(ok)]
                                                for c, m, ok in ev.history]}, fh)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["cr3bp-start", "cr3bp-nlp", "chain"])
    ap.add_argument("case", nargs="?", default="earth-venus")
    ap.add_argument("--src", default=None)
    ap.add_argument("--out", default="/tmp/nlp_share_start.json")
    ap.add_argument("--start", default="/tmp/nlp_share_start.json")
    ap.add_argument("--candidate", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=None)
    ap.add_argument("--radius", type=float, default=None)
    ap.add_argument("--maxiter", type=int, default=None)
    ap.add_argument("--stop-gain", type=float, default=None,
                    help="optimise_tr stop_gain [kg] (only where the code has it)")
    ap.add_argument("--halvings", type=int, default=None,
                    help="optimise_tr halvings (only where the code has it)")
    ap.add_argument("--stop-failed", type=float, default=None,
                    help="optimise_tr stop_failed (only where the code has it)")
    ap.add_argument("--max-wall", type=float, default=None)
    ap.add_argument("--dump", default=None)
    a = ap.parse_args()
    if a.src and os.environ.get("NLP_SHARE_SRC") != a.src:
        # orbit_opt from DIR: run again with DIR first on the module search path (orbit_opt is
        # imported only inside the modes, so nothing of it is loaded yet)
        path = os.pathsep.join(p for p in (a.src, os.environ.get("PYTHONPATH", "")) if p)
        env = dict(os.environ, NLP_SHARE_SRC=a.src, PYTHONPATH=path)
        sys.stdout.flush()
        os.execve(sys.executable, [sys.executable, os.path.abspath(__file__), *sys.argv[1:]], env)
    if a.what == "chain" and a.maxiter is None:
        a.maxiter = 40
    out = {"cr3bp-start": cr3bp_start, "cr3bp-nlp": cr3bp_nlp, "chain": chain}[a.what](a)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
