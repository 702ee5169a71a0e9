"""Paper-style figures for every stored solution: docs/figures/<solution>/*.png

  python research/figures.py
"""
from __future__ import annotations

import os

from orbit_opt.equinoctial import store as equinoctial_store
from orbit_opt import catalogue, solutions
from orbit_opt.views import plots
from orbit_opt.equinoctial.cost import TransferEvaluator, orbit_mee
from orbit_opt.equinoctial.trajectory import sample
from _support import ROOT   # research/_support.py

OUT = os.path.join(ROOT, "docs", "figures")


def main():
    for rec in solutions.load_all():
        p = catalogue.builtin(rec["problem"])
        ev = TransferEvaluator(p, tol=rec["integration_tolerance"])
        s = sample(ev, equinoctial_store.chi_of(rec))
        name = rec["_file"][:-5]
        orbits = [("initial orbit", plots.orbit_points(orbit_mee(p.initial_orbit, p.du_km), p.du_km)),
                  ("final orbit", plots.orbit_points(orbit_mee(p.final_orbit, p.du_km), p.du_km))]
        title = f"{name}: x7f {rec['x7f']:.4f}, t_f {rec['tf_s']:.0f} s, {rec['powered_arcs']} burns"
        paths = plots.trajectory_figures(os.path.join(OUT, name), "", s.t_s, s.states,
                                         s.position_km, s.switching_function, s.alpha_rad,
                                         s.beta_rad, s.throttle, orbits, title)
        print(name, ", ".join(os.path.relpath(v, ROOT) for v in paths.values()))


if __name__ == "__main__":
    main()
