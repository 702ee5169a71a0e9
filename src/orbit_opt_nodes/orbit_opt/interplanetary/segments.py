"""Long legs split by interior free points (paper 001 section 4.4: the paper's own free
intermediate points), internal to the fixed-chi solve: chi does not change.

Why: a leg of 1.5-1.9 years (GTOC3) is badly conditioned for shooting (Jacobian condition
~1e7). A chi step of 0.04 d in t0 already leaves the exact bang-bang Newton outside its basin
(residual 0.54 from the previous unknowns, no convergence), which is why the NLP over chi lost
the family. With the same legs cut into segments of <= 200 d, the same Newton converges from
the previous unknowns for a t0 step of 0.8 d (and switch-count changes 23 -> 22 -> 23 are
crossed), each solve 0.1-0.8 s.

A free point's epoch is not a chi variable: at a solution H is continuous there, so
dJ/dt_fp = H^- - H^+ = 0 (multileg module doc), and m_f does not depend on where the cut is.
The cuts sit at fixed fractions i/n of their leg, n per leg fixed from the leg's TOF upper
bound (segment_counts), so the layout of the unknowns does not change with chi and warm
starts carry over.

  segment_counts     n per leg from the TOF bounds [days] and max_segment_days
  segmented          ChainProblem with the free points inserted, and where the nodes went
  lift               unknowns of the unsegmented chain -> segmented (exact: propagation)
  merged             a segmented ChainSolution with one record per original leg
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from orbit_opt.interplanetary.chain_route import ChainSolution
from orbit_opt.interplanetary.chain_shooting import ChainNode, ChainProblem, MultiShooter


def segment_counts(tof_upper_days, max_segment_days: float | None) -> tuple:
    """Segments per leg: ceil(TOF upper bound / max_segment_days), at least 1 (None: 1)."""
    if not max_segment_days:
        return tuple(1 for _ in tof_upper_days)
    return tuple(max(1, math.ceil(float(t) / max_segment_days - 1e-9)) for t in tof_upper_days)


def segmented(cp: ChainProblem, counts) -> tuple:
    """(ChainProblem with counts[k] - 1 free points cut into leg k at fractions i/counts[k],
    index): index[j] = position of original node j in the segmented chain."""
    if len(counts) != cp.n_legs:
        raise ValueError(f"counts has {len(counts)} entries, the chain {cp.n_legs} legs")
    nodes, index = [], []
    for k, nd in enumerate(cp.nodes):
        index.append(len(nodes))
        nodes.append(nd)
        if k == cp.n_legs:
            break
        t0, dur = cp.leg_start_s(k), cp.leg_duration_s(k)
        n = int(counts[k])
        nodes += [ChainNode("free_point", t0 + dur * i / n, label=f"cut {k}.{i}")
                  for i in range(1, n)]
    return replace(cp, nodes=tuple(nodes)), tuple(index)


def lift(cp: ChainProblem, z, law: str, cp_seg: ChainProblem, index, p: float = 1.0) -> np.ndarray:
    """Unknowns z of cp (law, smoothing p) -> unknowns of cp_seg: original node blocks as
    they are, every free point the propagated state and costates at its epoch."""
    ms, ms_seg = MultiShooter(cp, law, p=p), MultiShooter(cp_seg, law, p=p)
    vals = [dict() for _ in cp_seg.nodes]
    for k in range(cp.n_legs + 1):
        vals[index[k]] = ms.block(z, k)
    for k in range(cp.n_legs):
        y0 = ms.start_state(k, z)
        t0 = cp.leg_start_s(k)
        for j in range(index[k] + 1, index[k + 1]):
            y = ms.prop.propagate(y0, (cp_seg.nodes[j].t_s - t0) / ms.sc.tu_s).y
            vals[j] = {"r": y[0:3], "v": y[3:6], "m": y[6:7], "lr": y[7:10], "lv": y[10:13],
                       "lm": y[13:14]}
    return ms_seg.pack(vals)


def merged(sol: ChainSolution, index) -> ChainSolution:
    """One leg record per original leg (x0, lambda0, H at its start from its first segment;
    xf, lambda_f, H at its end from its last; switch times of all its segments). z stays in
    the segmented layout (warm starts of the same segmentation)."""
    legs = []
    for a, b in zip(index[:-1], index[1:]):
        first, last = sol.legs[a], sol.legs[b - 1]
        legs.append({**first, "t1_s": last["t1_s"], "xf": last["xf"],
                     "lambda_f": last["lambda_f"], "hf_kg_s": last["hf_kg_s"],
                     "switch_times_s": [t for lg in sol.legs[a:b] for t in lg["switch_times_s"]]})
    return replace(sol, legs=legs, switch_times_s=[t for lg in legs for t in lg["switch_times_s"]],
                   node_index=tuple(index))
