"""GTOC3 (paper 001 section 4.4): does a leg-by-leg search over node epochs find Table 4's
basin, where the global stage's DE does not (gtoc3_exploration.py)?

Rendezvous nodes decouple the chain: a leg's energy-optimal cost depends on its own two
epochs only (and weakly on the mass it starts with, ignored here: every leg starts at m0).
The Earth gravity assist couples its two legs; two models of it:

  free    the leg into it ends at the Earth with a free velocity, the leg out of it starts
          there with a free velocity (a relaxation: an upper bound on m_f);
  vinf    both legs meet the Earth with one given |v_inf| (--vinf levels), free directions:
          the gravity assist's magnitude condition, its turn taken as free (r_p is a chi
          variable up to 10^6 km, and at r_p,min an Earth flyby turns v_inf = 2 km/s by up
          to 139 deg).

A leg out of the gravity assist is solved time-reversed (from the next body, velocities
negated, to the Earth with a free or given |v_inf|): the chain shooter has free final
velocities, not free initial ones. Every leg is one energy-optimal chain solve
(chain_route.energy_chain) on a grid of departure epoch and TOF with step --h days over the
epochs each leg can reach from the bounds. A dynamic programme over the node epochs
(stays and TOFs on the grid, the 10-year limit checked at the end) gives the best end
states; each one's path becomes a chi (r_p on r_p,min) that the pipeline's row model
(interplanetary.work.energy_rows: the whole chain's energy-optimal m_f) then judges, and
the pipeline's cold route (multileg.solve_at, through gtoc3_exploration._route) flies the
--route-top best of them at least 0.1 (bound-normalised) apart. Table 4's chi rounded to
the grid is ranked among the end states.

  python research/gtoc3_legwise.py [--h 20] [--vinf 0.75 --vinf 1.25 --vinf 2.0]
                                   [--top 32] [--route-top 8] [--processes 2]
                                   [--free-only] [--cache FILE]

--cache: the leg costs are written there (JSON) and read back when it exists. Last line: one
JSON object.
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import time

import numpy as np
from gtoc3_exploration import _route  # research/: the cold route of a chi, timed
from orbit_opt import catalogue
from orbit_opt.constants import DAY_S
from orbit_opt.ephemeris import body_state
from orbit_opt.interplanetary import cases, multileg
from orbit_opt.interplanetary.chain_route import energy_chain, energy_mass_chain
from orbit_opt.interplanetary.chain_shooting import ChainNode, ChainProblem
from orbit_opt.interplanetary.work import energy_rows

NAME = "paper001-gtoc3"
PB = cases.by_name(NAME)
TABLE4 = np.array(cases.PAPER_SOLUTIONS[NAME]["chi"], float)
M0 = PB.spacecraft.m0_kg


def _state(body, t):
    r, v, _ = body_state(body, t)
    return tuple(r), tuple(v)


def _neg(v):
    return tuple(-x for x in v)


def _two_nodes(n0, n1):
    sc = PB.spacecraft
    return ChainProblem((n0, n1), sc.m0_kg, sc.thrust_n, sc.isp_s, PB.mu_sun_km3_s2,
                        sc.g0_m_s2, tol=PB.integration_tol)


def leg_chain(k, td, ta, vinf):
    """Leg k between epochs td and ta [MJD2000] as a two-node chain; vinf: the |v_inf| at a
    gravity assist (None: free). A leg out of the assist is time-reversed: it starts at the
    next body with the velocities negated and ends at the assist's body."""
    dep, arr = PB.nodes[k], PB.nodes[k + 1]
    vinf0 = dep.vinf_km_s if k == 0 else 0.0
    if dep.type == "gravity_assist":
        r0, v0 = _state(arr.body, ta)
        r1, v1 = _state(dep.body, td)
        return _two_nodes(ChainNode("departure", 0.0, r0, _neg(v0), vinf_km_s=0.0),
                          ChainNode("flyby", (ta - td) * DAY_S, r1, _neg(v1), vinf_km_s=vinf))
    r0, v0 = _state(dep.body, td)
    r1, v1 = _state(arr.body, ta)
    end = (ChainNode("flyby", (ta - td) * DAY_S, r1, v1, vinf_km_s=vinf)
           if arr.type == "gravity_assist" else
           ChainNode("rendezvous", (ta - td) * DAY_S, r1, v1))
    return _two_nodes(ChainNode("departure", 0.0, r0, v0, vinf_km_s=vinf0), end)


def leg_cost(job):
    """(k, t_dep, t_arr, vinf) -> -ln(m_f / m0) of leg k's energy-optimal solve (inf if it
    fails); vinf None: the free model at a gravity assist (ignored elsewhere)."""
    try:
        cp = leg_chain(*job)
        _, e = energy_chain(cp, None, 1e-10)
        m = energy_mass_chain(cp, e.z)[-1] if e.converged else math.nan
        return -math.log(m) if m > 0 else math.inf
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return math.inf


def ga_speeds(epochs):
    """|v_inf| [km/s] at the gravity assist of the free model's two legs (in, out) on a path
    of node epochs (arrival, departure per node)."""
    out = []
    for k in sorted(_ga_legs()):
        cp = leg_chain(k, epochs[k][1], epochs[k + 1][0], None)
        E, e = energy_chain(cp, None, 1e-10)
        pr = E.propagate_leg(0, E.start_state(0, e.z))
        out.append(float(np.linalg.norm(np.array(pr.y[3:6]) * E.sc.vu_km_s
                                        - np.array(cp.nodes[1].v_km_s))))
    return out


def _stays():
    return [nd.stay_bounds_days or (0.0, 0.0) for nd in PB.nodes]


def _ga_legs():
    return {k for k in range(PB.n_legs)
            if "gravity_assist" in (PB.nodes[k].type, PB.nodes[k + 1].type)}


def _on_grid(lo, hi, h):
    """The multiples i h (i integer) within [lo, hi] [days]: epochs relative to t0's lower
    bound, or stays."""
    return [i * h for i in range(math.ceil(lo / h - 1e-9), math.floor(hi / h + 1e-9) + 1)]


def grid_jobs(h, levels):
    """Every leg's (k, t_dep, t_arr, vinf) on the epoch grid (t0's lower bound + i h):
    departures over the epochs leg k can reach from the bounds, arrivals at the grid epochs
    its TOF bounds allow; a leg at the gravity assist once per model level (None: free)."""
    base = PB.t0_bounds_mjd2000[0]
    lo, hi = 0.0, PB.t0_bounds_mjd2000[1] - base
    st, ga, jobs = _stays(), _ga_legs(), []
    for k in range(PB.n_legs):
        tof_lo, tof_hi = PB.tof_bounds_days[k]
        for td in _on_grid(lo, hi, h):
            for ta in _on_grid(td + tof_lo, td + tof_hi, h):
                for v in (levels if k in ga else [None]):
                    jobs.append((k, float(base + td), float(base + ta), v))
        lo, hi = lo + tof_lo + st[k + 1][0], hi + tof_hi + st[k + 1][1]
    return jobs


class Programme:
    """The dynamic programme over node epochs on the grid (index i: epoch base + i h)."""

    def __init__(self, h, jobs, costs, levels):
        self.h, self.base = h, PB.t0_bounds_mjd2000[0]
        self.n_t0 = round((PB.t0_bounds_mjd2000[1] - self.base) / h) + 1
        last = max(ta for _, _, ta, _ in jobs)
        self.n = round((last - self.base) / h) + 1
        self.levels = levels
        self.C = {}
        for (k, td, ta, v), c in zip(jobs, costs):
            m = self.C.setdefault((k, v), np.full((self.n, self.n), np.inf))
            if c is not None:
                m[self._i(td), self._i(ta)] = c

    def _i(self, t):
        return round((t - self.base) / self.h)

    def _stay(self, F, k):
        lo, hi = _stays()[k]
        s0, s1 = math.ceil(lo / self.h - 1e-9), math.floor(hi / self.h + 1e-9)
        G, S = np.full_like(F, np.inf), np.zeros(F.shape, int)
        for s in range(s0, s1 + 1):
            sh = np.full_like(F, np.inf)
            sh[:, s:] = F[:, :self.n - s]
            b = sh < G
            G[b], S[b] = sh[b], s
        return G, S

    @staticmethod
    def _leg(G, C):
        tot = G[:, :, None] + C[None, :, :]
        D = np.argmin(tot, axis=1)
        return np.take_along_axis(tot, D[:, None, :], 1)[:, 0, :], D

    def solve(self, model):
        """Best cost per (t0, final epoch) within the mission limit, and the back-pointers;
        model "free" or "vinf" (module docstring)."""
        F = np.full((self.n_t0, self.n), np.inf)
        F[np.arange(self.n_t0), np.arange(self.n_t0)] = 0.0
        ga, back, k = _ga_legs(), [], 0
        levels = [None] if model == "free" else self.levels
        while k < PB.n_legs:
            G, S = self._stay(F, k)
            if k in ga:          # the pair into and out of the gravity assist, per level
                best = np.full_like(F, np.inf)
                arg = [np.zeros(F.shape, int) for _ in range(3)]
                for j, v in enumerate(levels):
                    F1, D1 = self._leg(G, self.C[(k, v)])
                    F2, D2 = self._leg(F1, self.C[(k + 1, v)])
                    b = F2 < best
                    best[b] = F2[b]
                    arg[0][b], arg[1][b] = j, D2[b]
                    arg[2] = np.where(b, D1[np.arange(self.n_t0)[:, None], D2], arg[2])
                back.append(("pair", S, arg))
                F, k = best, k + 2
            else:
                F, D = self._leg(G, self.C[(k, None)])
                back.append(("leg", S, D))
                k += 1
        t0 = self.base + self.h * np.arange(self.n_t0)
        te = self.base + self.h * np.arange(self.n)
        ok = te[None, :] - t0[:, None] <= PB.max_mission_days + 1e-9
        return np.where(ok, F, np.inf), back

    def path(self, back, i, a, model):
        """The node epochs (arrival, departure per node) of end state (i, a), and its level."""
        ep, level = [(a, a)], None
        for kind, S, arg in reversed(back):
            if kind == "leg":
                d = arg[i, ep[0][0]]
                ep.insert(0, (d - S[i, d], d))
            else:
                j, g = arg[0][i, ep[0][0]], arg[1][i, ep[0][0]]
                d = arg[2][i, ep[0][0]]
                level = None if model == "free" else self.levels[j]
                ep.insert(0, (g, g))
                ep.insert(0, (d - S[i, d], d))
        ep[0] = (i, i)
        return [(self.base + self.h * x, self.base + self.h * y) for x, y in ep], level


def chi_of(epochs):
    """chi (multileg.chi_names order) of node epochs, r_p on r_p,min."""
    tofs = [epochs[j + 1][0] - epochs[j][1] for j in range(PB.n_legs)]
    stays = [epochs[j][1] - epochs[j][0] for j, nd in enumerate(PB.nodes[1:-1], 1)
             if nd.type == "rendezvous"]
    rps = [nd.rp_bounds_km[0] for nd in PB.nodes[1:-1] if nd.type == "gravity_assist"]
    return [epochs[0][0]] + tofs + stays + rps


def _row(chi):
    return energy_rows(catalogue.builtin(NAME), [chi])[0].tolist()


def _distinct(top, n, span):
    """The n best rows of top by their chain energy, at least 0.1 (bound-normalised) apart."""
    out = []
    for t in sorted((t for t in top if t["chain_energy_m_f_kg"]),
                    key=lambda t: -t["chain_energy_m_f_kg"]):
        c = np.array(t["chi"])
        if all(np.linalg.norm((c - np.array(o)) / span) > 0.1 for o in out):
            out.append(t["chi"])
        if len(out) == n:
            break
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--h", type=float, default=20.0)
    ap.add_argument("--vinf", type=float, action="append")
    ap.add_argument("--top", type=int, default=32)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--route-top", type=int, default=8)
    ap.add_argument("--free-only", action="store_true",
                    help="the free model alone (no legs at a given |v_inf|)")
    ap.add_argument("--cache")
    args = ap.parse_args()
    levels = [] if args.free_only else (args.vinf or [0.75, 1.25, 2.0])
    lo, hi = (np.array(multileg.chi_bounds(PB), float).T)
    t = time.perf_counter()
    jobs = grid_jobs(args.h, [None] + levels)
    with mp.get_context("fork").Pool(args.processes) as pool:
        if args.cache and os.path.exists(args.cache):
            with open(args.cache) as f:
                cached = json.load(f)
            if (cached["h"], cached["levels"]) != (args.h, levels):
                raise SystemExit(f"{args.cache} holds --h {cached['h']}, levels "
                                 f"{cached['levels']}: not this run's")
            costs = cached["costs"]
            grid_s = None
        else:
            costs = [c if math.isfinite(c) else None
                     for c in pool.map(leg_cost, jobs, chunksize=20)]
            grid_s = time.perf_counter() - t
            if args.cache:
                with open(args.cache, "w") as f:
                    json.dump({"h": args.h, "levels": levels, "costs": costs}, f)
        print(json.dumps({"leg_solves": len(jobs), "failed": sum(c is None for c in costs),
                          "grid_wall_s": grid_s}), flush=True)
        dp = Programme(args.h, jobs, costs, levels)
        out = {"h": args.h, "vinf_levels": levels, "leg_solves": len(jobs),
               "failed_leg_solves": sum(c is None for c in costs), "grid_wall_s": grid_s}
        ep4 = multileg.node_epochs(PB, TABLE4)
        t4 = [(dp._i(a), dp._i(b)) for a, b in ep4]
        free4 = sum(leg_cost((k, ep4[k][1], ep4[k + 1][0], None)) for k in range(PB.n_legs))
        out["table4_exact"] = {"free_model_m_f_kg": M0 * math.exp(-free4),
                               "chain_energy_m_f_kg": _row(list(TABLE4))[0]}
        print(json.dumps(out["table4_exact"]), flush=True)
        for model in ("free",) if args.free_only else ("free", "vinf"):
            F, back = dp.solve(model)
            finite = np.sort(F[np.isfinite(F)])
            ends = np.argsort(F, axis=None)[:args.top]
            paths = [dp.path(back, *np.unravel_index(o, F.shape), model) for o in ends]
            chis = [chi_of(p) for p, _ in paths]
            rows = pool.map(_row, chis)
            top = []
            for o, (p, lev), chi, r in zip(ends, paths, chis, rows):
                top.append({"programme_m_f_kg": M0 * math.exp(-F.flat[o]), "vinf": lev,
                            "chi": chi, "chain_energy_m_f_kg": r[0] if r[1] > 0 else None,
                            "distance_to_table4": float(np.linalg.norm((np.array(chi) - TABLE4)
                                                                       / (hi - lo)))})
                print(json.dumps({"model": model, **top[-1]}), flush=True)
            # Table 4's path on the grid, each leg at the model's best level
            t4_cost = _path_cost(dp, t4, model)
            conv = [x["chain_energy_m_f_kg"] for x in top if x["chain_energy_m_f_kg"]]
            out[model] = {"top": top, "end_states": len(finite),
                          "best_programme_m_f_kg": top[0]["programme_m_f_kg"],
                          "top_rows_converged": len(conv),
                          "best_chain_energy_m_f_kg": max(conv, default=None),
                          # None: Table 4's rounded epochs leave a TOF or stay off the grid
                          "table4_programme_m_f_kg": (M0 * math.exp(-t4_cost)
                                                      if math.isfinite(t4_cost) else None),
                          "table4_rank": (int((finite < t4_cost).sum()) + 1
                                          if math.isfinite(t4_cost) else None)}
            if model == "free":
                out[model]["ga_vinf_km_s_of_best_path"] = ga_speeds(paths[0][0])
            routes = pool.map(_route, _distinct(top, args.route_top, hi - lo))
            for r in routes:
                print(json.dumps({"model": model, **r}), flush=True)
            out[model]["routes"] = routes
            print(json.dumps({"model": model, **{k: v for k, v in out[model].items()
                                                 if k != "top"}}), flush=True)
    out["wall_s"] = time.perf_counter() - t
    print(json.dumps(out))


def _path_cost(dp, ep, model):
    """The programme's cost of a given path of grid epochs (index pairs per node)."""
    ga, best = _ga_legs(), math.inf
    for v in ([None] if model == "free" else dp.levels):
        c = sum(dp.C[(k, v if k in ga else None)][ep[k][1], ep[k + 1][0]]
                for k in range(PB.n_legs))
        best = min(best, c)
    return best


if __name__ == "__main__":
    main()
