"""Dense samples of a transfer for figures and the Trajectory message."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.equinoctial.elements import mee_to_cartesian


@dataclass
class Samples:
    t_s: np.ndarray
    states: np.ndarray          # (n, 7) MEE x1..x7
    costates: np.ndarray        # (n, 7)
    position_km: np.ndarray     # (n, 3)
    switching_function: np.ndarray
    alpha_rad: np.ndarray
    beta_rad: np.ndarray
    throttle: np.ndarray
    arcs: list = field(default_factory=list)   # (powered, t_start_s, t_end_s)


def sample(ev: TransferEvaluator, chi, points_per_arc: int = 200,
           points_per_tu: float = 4.0) -> Samples:
    """Re-propagate chi and sample each arc (endpoints included); alpha, beta per eq. (20)."""
    e = ev.evaluate(chi, record=True)
    du = ev.problem.du_km
    rows = []
    for t0, t1, thr, c_out in e.segments:
        if t1 <= t0:
            continue
        n = max(points_per_arc, int((t1 - t0) * points_per_tu))
        ts = np.linspace(t0, t1, n)
        for t, y in zip(ts, c_out(ts)):
            rows.append((t, thr, y))
    t_s, st, co, pos, S, al, be, th = [], [], [], [], [], [], [], []
    for t, thr, y in rows:
        _, s_val, _, btl = ev.prop.diagnostics(y, throttle=thr)
        d = -np.asarray(btl) / max(np.linalg.norm(btl), 1e-300)   # LVLH (r, theta, h)
        r, _ = mee_to_cartesian(y[:6])
        t_s.append(t * ev.tu_s)
        st.append(y[:7])
        co.append(y[7:])
        pos.append(r * du)
        S.append(s_val)
        al.append(np.arctan2(d[0], d[1]))          # a_r = sin(a) cos(b), a_t = cos(a) cos(b)
        be.append(np.arcsin(np.clip(d[2], -1, 1)))
        th.append(thr)
    return Samples(np.array(t_s), np.array(st), np.array(co), np.array(pos), np.array(S),
                   np.array(al), np.array(be), np.array(th), e.arcs)
