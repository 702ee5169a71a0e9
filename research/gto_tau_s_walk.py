"""GTO -> L1 halo: how m_f depends on where the spiral stops (tau_s), each tau_s with the leg's
TOF and tau_h optimised, walked from the stored solution.

  python research/gto_tau_s_walk.py [--to 6.0] [--step 0.4] [--rounds 40]
                                    [--from-record FILE]

From the stored solution (or FILE), tau_s moves by `step` TU toward `to`; at each tau_s the
previous optimum is tracked there (nlp.ChiEvaluator.track, bang-bang) with the TOF
lengthened by the spiral time removed (same arrival time and halo point) and the trust-box NLP
(nlp.optimise_tr) maximises m_f over (TOF, tau_h) with tau_s fixed. Per step: tau_s, m_f,
TOF, tau_h, switches, d m_f / d tau_s (costate gradient of the full problem), wall time.
A profile m_f(tau_s) with a second maximum is a second basin of the full problem; the last
line's JSON names the best point, which `--save FILE` writes as a record (store format) for
the full NLP (research/cr3bp_resume.py) to climb.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from orbit_opt.cr3bp import store
from orbit_opt.cr3bp.nlp import ChiEvaluator, Point, optimise_tr
from orbit_opt.cr3bp.resume import gto_problem, unknowns

TAU_S = 1   # index of tau_s in the GTO problem's chi


class FixedTauS:
    """The GTO problem with tau_s held at a value: chi = (TOF, tau_h); everything else is the
    full problem's."""

    def __init__(self, full, tau_s: float):
        self.full, self.tau_s = full, float(tau_s)
        self.chi_names = ("tof", "tau_h")

    def __getattr__(self, name):
        return getattr(self.full, name)

    def whole(self, chi):
        return np.array([chi[0], self.tau_s, chi[1]], float)

    def lower(self):
        return np.delete(self.full.lower(), TAU_S)

    def upper(self):
        return np.delete(self.full.upper(), TAU_S)

    def periods(self):
        return np.delete(np.asarray(self.full.periods(), float), TAU_S)

    def boundary(self, chi):
        return self.full.boundary(self.whole(chi))

    def boundary_jacobian(self, chi):
        d0, df, dt = self.full.boundary_jacobian(self.whole(chi))
        return np.delete(d0, TAU_S, 1), np.delete(df, TAU_S, 1), np.delete(dt, TAU_S)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--to", type=float, default=6.0)
    ap.add_argument("--step", type=float, default=0.4)
    ap.add_argument("--rounds", type=int, default=40)
    ap.add_argument("--from-record", default=None)
    ap.add_argument("--save", default=None)
    a = ap.parse_args()
    rec = json.load(open(a.from_record)) if a.from_record else store.load("gto-l1halo")
    full = gto_problem(rec)
    leg = full.leg_solver()
    m0 = full.spacecraft.m0_kg
    chi = np.array([rec["chi"][k] for k in full.chi_names], float)
    fev = ChiEvaluator(full, leg=leg)
    res = leg.bang_bang(*full.boundary(chi), unknowns(rec))
    assert res.converged, "the start record does not re-solve"
    rows, best = [], (res.m_f, chi.copy(), res)
    sign = -1.0 if a.to < chi[TAU_S] else 1.0
    targets = np.arange(chi[TAU_S], a.to - 1e-9 * sign, sign * a.step)[1:]
    t_all = time.perf_counter()
    for ts in targets:
        t = time.perf_counter()
        pb = FixedTauS(full, ts)
        ev = ChiEvaluator(pb, leg=leg)
        sub = np.delete(chi, TAU_S)
        # the leg starts where the spiral now stops and arrives when it did: TOF takes up
        # the spiral's lost time (clipped to its bound)
        sub[0] = min(sub[0] + (chi[TAU_S] - ts), full.upper()[0])
        start_res = ChiEvaluator(full, leg=leg).track(pb.whole(sub), Point(chi, res))
        if not start_res.converged:
            rows.append(dict(tau_s=float(ts), error="track to this tau_s failed"))
            print(json.dumps(rows[-1]), flush=True)
            break
        start = Point(sub, start_res)
        ev.archive.append(start)
        o = optimise_tr(ev, start, radius=0.01, rounds=a.rounds, maxiter=10, halvings=4)
        pt = Point(o.chi, o.res) if o.res.converged and o.res.m_f >= start_res.m_f else start
        chi, res = pb.whole(pt.chi), pt.res
        g = fev.costate_gradient(chi, res)
        rows.append(dict(tau_s=float(ts), tau_s_days=float(full.constants.tu_to_days(ts)),
                         m_f_kg=float(res.m_f * m0), tof_days=float(full.constants.tu_to_days(
                             chi[0])), tau_h=float(chi[2]), switches=len(res.switch_times),
                         dmf_dtau_s_kg=float(g[TAU_S] * m0), dmf_dtof_kg=float(g[0] * m0),
                         nfev=int(o.nfev), message=o.message,
                         wall_s=round(time.perf_counter() - t, 1)))
        print(json.dumps(rows[-1]), flush=True)
        if res.m_f > best[0]:
            best = (res.m_f, chi.copy(), res)
    out = dict(start=rec["m_f_kg"], best_m_f_kg=float(best[0] * m0),
               best_chi=dict(zip(full.chi_names, map(float, best[1]))),
               wall_s=round(time.perf_counter() - t_all, 1), rows=rows)
    if a.save:
        r = store.build_record(full, best[1], best[2])
        json.dump(r, open(a.save, "w"))
        out["saved"] = a.save
    print(json.dumps(out))


if __name__ == "__main__":
    main()
