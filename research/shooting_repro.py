"""Exact outputs (repr) of the routes every dynamics runs through shooting/: the two-body
leg (Earth-Mars at the paper's fuel epochs), the two-body chain (Earth-Venus at the paper's
chi), the CR3BP L1 -> L2 leg (at the pipeline's optimum and the paper's chi, and the
A_z 10 000 km neighbour) and 4 rounds of the CR3BP trust-box NLP. For before/after checks
of a refactor: run on both trees and compare.

    .venv/bin/python research/shooting_repro.py [--out FILE]

Last line: one JSON object."""
import json, sys, time
import numpy as np
from orbit_opt.interplanetary.leg_route import solve_leg
from orbit_opt.interplanetary import earth_mars, cases as catalogue, multileg
from orbit_opt.cr3bp.leg import LegSolver, CR3BPRouteOptions
from orbit_opt.cr3bp.problem import HaloToHaloProblem, HaloSpec
from orbit_opt.cr3bp.nlp import ChiEvaluator, optimise_tr

out = {}
def rec(name, **kw):
    out[name] = kw
    print(name, {k: v for k, v in kw.items() if k in ("m_f", "wall", "stages", "law")}, flush=True)

t = time.perf_counter()
pb = earth_mars()
s = solve_leg(pb.leg_problem(4260.62, 4735.1 - 4260.62))
rec("leg_earth_mars", m_f=repr(s.m_f_kg), z=[repr(v) for v in s.z], law=s.law,
    stages=[(r.stage, r.p, r.converged, r.nfev) for r in s.stages], wall=time.perf_counter() - t)

t = time.perf_counter()
pv = catalogue.by_name("paper001-earth-venus")
chi = np.array(catalogue.PAPER_SOLUTIONS[pv.name]["chi"], float)
s = multileg.solve_at(pv, chi)
rec("chain_earth_venus", m_f=repr(s.m_f_kg), z=[repr(v) for v in s.z], law=s.law,
    stages=[(r.stage, r.p, r.converged, r.nfev) for r in s.stages], wall=time.perf_counter() - t)

P0 = HaloToHaloProblem()
for name, p, chi, ro in (("cr3bp_l1l2", P0, [P0.constants.days_to_tu(13.9782), 0.180911, 1.798613], CR3BPRouteOptions()),
                ("cr3bp_l1l2_paper", P0, [P0.constants.days_to_tu(13.48), 0.3451, 1.4874], CR3BPRouteOptions()),
                ("cr3bp_l1l2_10k", HaloToHaloProblem(departure=HaloSpec("L1", 10000.0),
                                                      arrival=HaloSpec("L2", 10000.0)), [P0.constants.days_to_tu(13.48), 0.3451, 1.4874], CR3BPRouteOptions(energy_starts=12))):
    t = time.perf_counter()
    chi = np.array(chi)
    x0, xf, tof = p.boundary(chi)
    leg = LegSolver(p.spacecraft, p.constants)
    r = leg.solve(x0, xf, tof, ro, p.act_origin)
    rec(name, m_f=repr(r.m_f), z=[repr(v) for v in r.z], law=r.law,
        stages=[(s_[0], s_[1], s_[2], s_[3]) for s_ in r.stages], wall=time.perf_counter() - t)
    if name == "cr3bp_l1l2" and r.converged:
        t = time.perf_counter()
        ev = ChiEvaluator(p, leg=leg)
        from orbit_opt.cr3bp.nlp import Point
        st = Point(chi, r)
        ev.archive.append(st)
        o = optimise_tr(ev, st, radius=0.005, rounds=4)
        rec("cr3bp_l1l2_nlp4", m_f=repr(o.res.m_f), chi=[repr(v) for v in o.chi], nfev=o.nfev,
            wall=time.perf_counter() - t)
if "--out" in sys.argv:
    json.dump(out, open(sys.argv[sys.argv.index("--out") + 1], "w"), indent=1)
print(json.dumps(out))
