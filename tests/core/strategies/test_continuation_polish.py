"""method=continuation on a user's Earth-orbit transfer (not the paper's): its min-fuel
families stop at a change of the switching structure before H = 0, and the best family point,
polished with t_f free, is a verified free-time extremal that reaches the target orbit when
re-propagated by the tests' own equations (bench/paper000_user.py runs the whole bed)."""
import math

import numpy as np

from export_reference import _mee_reference
from orbit_opt import registry, schema, strategies
from orbit_opt.equinoctial.problem import PARAMETER_NAMES

SC = {"max_thrust_n": 1000.0, "initial_mass_kg": 3000.0, "exhaust_velocity_m_s": 3922.6}
BOUNDS = {"lambda1_0": [-1.0, 1.0], "lambda2_0": [-1.0, 1.0], "lambda3_0": [-1.0, 1.0],
          "lambda4_0": [-1.0, 1.0], "lambda5_0": [-1.0, 1.0], "lambda7_0": [-10.0, 10.0],
          "x6_0_rad": [-math.pi, math.pi], "tf_s": [5000.0, 25000.0]}


def test_a_family_stopped_by_a_structure_change_is_polished_into_a_verified_extremal(tmp_path):
    doc = {"dynamics": "mee", "name": "user-eccentric-circularise", "spacecraft": SC,
           "initial_orbit": {"a_km": 9000.0, "e": 0.2, "i_deg": 10.0, "raan_deg": 20.0,
                             "argp_deg": 30.0},
           "final_orbit": {"a_km": 10000.0, "e": 0.01, "i_deg": 10.0, "raan_deg": 20.0},
           "bounds": BOUNDS, "method": "continuation"}
    path = tmp_path / "user.yaml"
    path.write_text(schema.to_yaml(doc))
    p = registry.load_problem_file(str(path))
    out = strategies.solve_local(p)
    assert out.status == "converged", out.note
    assert "structure repair failed" in out.note and "polished" in out.note
    e = out.evaluation
    assert e.j_mod <= p.refinement.accept_j_mod
    assert 5000.0 <= e.tf_s <= 25000.0 and 0.0 < e.x7f < 1.0
    # the target orbit, reached by an independent propagation of the returned chi
    ref = _mee_reference({"parameters": dict(zip(PARAMETER_NAMES, out.chi)), "tf_s": e.tf_s}, p)
    r, v, _ = ref.state(0, np.array([e.tf_s]))
    r, v = r[0], v[0]
    mu = p.mu_km3_s2
    a = 1.0 / (2.0 / np.linalg.norm(r) - v @ v / mu)
    ecc = np.linalg.norm(np.cross(v, np.cross(r, v)) / mu - r / np.linalg.norm(r))
    assert abs(a - 10000.0) < 1e-3 and abs(ecc - 0.01) < 1e-6
