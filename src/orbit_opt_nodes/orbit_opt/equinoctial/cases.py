"""Paper 000's cases for the catalogue: the Table 2 transfer with the section 5.1 spacecraft.

Windows for the Table 6 thrust cases are not printed in the paper; ours bracket the printed
t_f by a factor of about 0.7-1.4 (see README).
"""
from __future__ import annotations

import math

from orbit_opt.constants import DAY_S

PAPER000_INITIAL = dict(a_km=6571.004, e=0.01, i_deg=1.0, raan_deg=30.0, argp_deg=10.0,
                        true_anomaly_deg=0.0, true_anomaly_free=True)

PAPER000_FINAL = dict(a_km=10000.0, e=0.0, i_deg=65.0, raan_deg=30.0, argp_deg=0.0,
                      true_anomaly_deg=0.0, true_anomaly_free=True)


def _paper000(name, description, thrust_n, tf_window_s, cost_variant="eq31", **de):
    bounds = {f"lambda{i}_0": [-1.0, 1.0] for i in (1, 2, 3, 4, 5)}
    bounds["lambda7_0"] = [-10.0, 10.0]
    bounds["x6_0_rad"] = [-math.pi, math.pi]
    bounds["tf_s"] = list(tf_window_s)
    return dict(name=name, description=description,
                initial_orbit=dict(PAPER000_INITIAL), final_orbit=dict(PAPER000_FINAL),
                spacecraft=dict(max_thrust_n=thrust_n, initial_mass_kg=3000.0,
                                exhaust_velocity_m_s=3922.6),
                bounds=bounds, cost_variant=cost_variant, de=dict(de))

_BUILTIN = [
    _paper000("paper000-reference", "Paper 000 section 5.1: t_f in [10000, 25000] s "
              "(paper: t_f 20294 s, x7f 0.159)", 1000.0, (10000.0, 25000.0)),
    _paper000("paper000-global", "Paper 000 section 5.2: t_f in [20000, 40000] s "
              "(paper: t_f 29729 s, x7f 0.179)", 1000.0, (20000.0, 40000.0)),
    _paper000("paper000-500N", "Paper 000 Table 6 case 1, T = 500 N, J_mod with plain H_f "
              "(paper: t_f 42890 s, x7f 0.168, 5 powered arcs)", 500.0, (30000.0, 60000.0),
              cost_variant="plain_hf"),
    _paper000("paper000-100N", "Paper 000 Table 6 case 2, T = 100 N, J_mod with "
              "100 H_f/std(.., lambda7) (paper: t_f 1.71 d, x7f 0.101, 9 powered arcs)",
              100.0, (1.2 * DAY_S, 2.4 * DAY_S), cost_variant="eq31_lambda7_x100"),
    _paper000("paper000-10N", "Paper 000 Table 6 case 3, T = 10 N, J_mod with plain H_f "
              "(paper: t_f 12.71 d, x7f 0.0666, one powered arc)", 10.0,
              (9.0 * DAY_S, 18.0 * DAY_S), cost_variant="plain_hf"),
]

# The paper's printed transfers (label, t_f s, x7f) at each problem's thrust, for figures.
_PRINTED_1000N = [("transfer 4", 10651.0, 0.0945), ("transfer 3", 19838.0, 0.123),
                  ("reference", 20294.0, 0.159), ("global", 29729.0, 0.179)]

PRINTED_TRANSFERS = {
    "paper000-reference": _PRINTED_1000N,
    "paper000-global": _PRINTED_1000N,
    "paper000-500N": [("case 1", 42890.0, 0.168)],
    "paper000-100N": [("case 2", 1.71 * DAY_S, 0.101)],
    "paper000-10N": [("case 3", 12.71 * DAY_S, 0.0666)],
}


def catalogue_entries() -> list[dict]:
    """Paper 000's cases as catalogue dicts (problem.problem_from_dict's input)."""
    return list(_BUILTIN)
