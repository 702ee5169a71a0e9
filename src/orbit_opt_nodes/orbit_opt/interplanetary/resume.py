"""A stored chain record (multileg.solution_record) back into solver unknowns, so the NLP
over chi can resume from it without re-running the route or re-walking the path.

Each node's block comes from the record's leg starts (x0 [km, km/s, kg], lambda0 [kg/km,
kg s/km, -]) in internal units; a free-direction departure from lambda_v(t0) = -nu u; a
gravity assist's multipliers pi start at zero (they enter its lambda_v rows linearly, the
Newton check solves them). Then segments.lift cuts the legs and one exact bang-bang Newton
solve checks it (the record is a solution, so this is a polish)."""
from __future__ import annotations

import numpy as np

from orbit_opt.interplanetary import multileg, segments
from orbit_opt.interplanetary.chain_route import ChainSolution, solve_chain
from orbit_opt.interplanetary.chain_shooting import MultiShooter
from orbit_opt.interplanetary.leg_route import TwoBodyRouteOptions
from orbit_opt.interplanetary.problem import InterplanetaryProblem


def record_chi(pb: InterplanetaryProblem, rec: dict) -> np.ndarray:
    """chi of the record, in multileg.chi_names order (KeyError if a name is missing)."""
    return np.array([rec["chi"][n] for n in multileg.chi_names(pb)], float)


def unknowns(pb: InterplanetaryProblem, rec: dict, chi) -> np.ndarray:
    """Exact bang-bang unknowns of the uncut chain at chi from the record's legs."""
    cp = multileg.chain_problem(pb, chi)
    ms = MultiShooter(cp, "bang_bang")
    sc = ms.sc
    vals = []
    for j in range(cp.n_legs + 1):
        names = ms.layout[j][2]
        if j == cp.n_legs:
            vals.append({})
            continue
        leg = rec["legs"][j]
        y = np.concatenate([sc.state_to_internal(leg["x0"]), sc.costate_to_internal(leg["lambda0"])])
        d = {"r": y[0:3], "v": y[3:6], "m": y[6:7], "lr": y[7:10], "lv": y[10:13], "lm": y[13:14],
             "pi": np.zeros(2)}
        if "ang" in names:            # lambda_v(t0) = -nu u, u the v_inf direction
            u = y[3:6] - ms.vb[0]
            u = u / np.linalg.norm(u)
            d["nu"] = np.array([-(y[10:13] @ u)])
            d["ang"] = ms.angles_of(u)
        vals.append({k: v for k, v in d.items() if k in names})
    return ms.pack(vals)


def solution(pb: InterplanetaryProblem, rec: dict, counts,
             opts: TwoBodyRouteOptions = TwoBodyRouteOptions()) -> tuple:
    """(chi, ChainSolution on the chain cut by counts) from the record; the solution's
    converged flag says whether the Newton check held."""
    chi = record_chi(pb, rec)
    cp = multileg.chain_problem(pb, chi)
    cps, index = segments.segmented(cp, counts)
    z = segments.lift(cp, unknowns(pb, rec, chi), "bang_bang", cps, index)
    s: ChainSolution = solve_chain(cps, None, opts, fuel_z0=z)
    return chi, segments.merged(s, index)
