"""Earth-Apophis-Earth (paper 001 section 4.3): how m_f depends on what the paper leaves open,
the Apophis ephemeris and the return condition, measured from the stored optimum.

  python research/apophis_bracket.py [--shifts 0.25,0.5,1] [--maxiter 20] [--max-wall 300]
                                     [--only NAME]

Variants, each the route (multileg.solve_at) at the stored optimum's chi, then the NLP over
chi (multileg.optimise) from there:
  rendezvous       the catalogue's model (Earth rendezvous at the end), as stored;
  flyby-return     the return as a flyby of the Earth with a free v_inf (a bracket: the
                   rendezvous is the stricter condition);
  M0+x / M0-x      Apophis' mean anomaly at its element epoch moved by x deg (the catalogue's
                   JPL#218 2021 elements otherwise), a stand-in for the along-track error of
                   propagating 2021 elements back to 2012-2013 by Kepler's equation alone
                   (no planets, no 2013 Earth encounter);
  a+x              its semi-major axis moved by x 1e-4 AU (the same mean anomaly at epoch:
                   the mean motion changes, so does the along-track drift over 8 years).
Last line: JSON with m_f per variant (route and NLP), chi, and d m_f / d M0.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import time

import numpy as np

from orbit_opt.ephemeris import small_bodies
from orbit_opt.interplanetary import cases as catalogue, multileg
from orbit_opt.interplanetary.problem import Node
from orbit_opt.interplanetary import store as solution_io

NAME = "paper001-earth-apophis-earth"


def apophis_elements() -> dict:
    return copy.deepcopy(small_bodies.catalogue()["bodies"]["apophis"]["elements"])


def variants(shifts) -> dict:
    base = catalogue.by_name(NAME)
    out = {"rendezvous": base,
           "flyby-return": dataclasses.replace(base, nodes=base.nodes[:-1] + (
               Node("flyby", "earth", None),))}
    for x in shifts:
        for sign in (1, -1):
            el = apophis_elements()
            el["mean_anomaly_deg"] += sign * x
            key = f"M0{'+' if sign > 0 else '-'}{x:g}"
            out[key] = _with_apophis(base, el, key)
    for x in shifts:
        el = apophis_elements()
        el["a_au"] += x * 1e-4
        out[f"a+{x:g}e-4"] = _with_apophis(base, el, f"a+{x:g}e-4")
    return out


def _with_apophis(base, el, key):
    # one body name per variant: the body registry is per process
    name = f"apophis {key}"
    nodes = tuple(dataclasses.replace(n, body=name) if n.body == "apophis" else n
                  for n in base.nodes)
    return dataclasses.replace(base, nodes=nodes, bodies={name: {"elements": el}})


def run(pb, chi, a) -> dict:
    t = time.perf_counter()
    sol = multileg.solve_at(pb, chi)
    out = dict(route_m_f_kg=sol.m_f_kg if sol.converged else None, law=sol.law,
               route_switches=len(sol.switch_times_s), route_s=round(time.perf_counter() - t, 1))
    if not sol.converged or sol.law != "bang_bang":
        return out
    t = time.perf_counter()
    res = multileg.optimise(pb, chi, maxiter=a.maxiter, max_wall_s=a.max_wall)
    out.update(nlp_m_f_kg=res.m_f_kg, chi=res.chi.tolist(), active_bounds=res.active_bounds,
               switches=len(res.solution.switch_times_s), message=res.message,
               nlp_s=round(time.perf_counter() - t, 1))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shifts", default="0.25,0.5,1")
    ap.add_argument("--maxiter", type=int, default=20)
    ap.add_argument("--max-wall", type=float, default=300.0)
    ap.add_argument("--only", default=None)
    a = ap.parse_args()
    rec = solution_io.load(NAME)
    chi = np.array(list(rec["chi"].values()), float)
    rows = {}
    for name, pb in variants([float(x) for x in a.shifts.split(",")]).items():
        if a.only and name != a.only:
            continue
        rows[name] = run(pb, chi, a)
        print(json.dumps({name: rows[name]}), flush=True)
    print(json.dumps(dict(start_chi=chi.tolist(), stored_m_f_kg=rec["m_f_kg"], paper_m_f_kg=1432.0,
                          variants=rows)))


if __name__ == "__main__":
    main()
