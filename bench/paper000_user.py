"""Paper 000's dynamics on transfers that are not the paper's: eight Earth-orbit transfers of
our own (plane changes, an eccentric departure, 2000 N and 500 N, a late t_f window), each
requested as a user would, through the real graph (`orbit-opt up`, 2 evaluators) with
`orbit-opt request FILE --timeout 120` (method=auto, the built-in spacecraft unless stated),
then verified independently: the returned chi re-propagated by scipy's DOP853 on Cartesian
equations typed in tests/support/export_reference.py, its final orbit compared with the
target.

  python bench/paper000_user.py [--timeout 120] [--only NAME]

Last line: one JSON object {name: {status, wall_s, x7f, tf_s, error, check}}.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "support"))
from export_reference import _mee_reference  # noqa: E402  (the tests' independent equations)

from orbit_opt import registry, schema  # noqa: E402

LIBEXEC = os.path.join(ROOT, "ros_ws", "install", "orbit_opt_nodes", "lib", "orbit_opt_nodes")
BOUNDS = {"lambda1_0": [-1.0, 1.0], "lambda2_0": [-1.0, 1.0], "lambda3_0": [-1.0, 1.0],
          "lambda4_0": [-1.0, 1.0], "lambda5_0": [-1.0, 1.0], "lambda7_0": [-10.0, 10.0],
          "x6_0_rad": [-math.pi, math.pi]}
SC = {"max_thrust_n": 1000.0, "initial_mass_kg": 3000.0, "exhaust_velocity_m_s": 3922.6}

# name: (initial orbit, final orbit, tf_s bounds, thrust N)
TRANSFERS = {
    "leo-plane-change": ({"a_km": 7000.0, "e": 0.001, "i_deg": 28.5, "raan_deg": 40.0},
                         {"a_km": 10000.0, "e": 0.0, "i_deg": 60.0, "raan_deg": 40.0},
                         [10000.0, 25000.0], 1000.0),
    "leo-meo-45": ({"a_km": 7000.0, "e": 0.001, "i_deg": 28.5, "raan_deg": 40.0},
                   {"a_km": 12000.0, "e": 0.0, "i_deg": 45.0, "raan_deg": 40.0},
                   [10000.0, 30000.0], 1000.0),
    "eccentric-circularise": ({"a_km": 9000.0, "e": 0.2, "i_deg": 10.0, "raan_deg": 20.0,
                               "argp_deg": 30.0},
                              {"a_km": 10000.0, "e": 0.01, "i_deg": 10.0, "raan_deg": 20.0},
                              [5000.0, 25000.0], 1000.0),
    "eccentric-to-inclined": ({"a_km": 6700.0, "e": 0.05, "i_deg": 5.0, "raan_deg": 60.0,
                               "argp_deg": 20.0},
                              {"a_km": 12000.0, "e": 0.02, "i_deg": 50.0, "raan_deg": 60.0},
                              [10000.0, 30000.0], 1000.0),
    "2000N-raise": ({"a_km": 6800.0, "e": 0.01, "i_deg": 5.0, "raan_deg": 0.0},
                    {"a_km": 11000.0, "e": 0.0, "i_deg": 30.0, "raan_deg": 0.0},
                    [5000.0, 20000.0], 2000.0),
    "small-plane-change": ({"a_km": 7000.0, "e": 0.001, "i_deg": 0.5, "raan_deg": 0.0},
                           {"a_km": 8000.0, "e": 0.0, "i_deg": 10.0, "raan_deg": 0.0},
                           [3000.0, 15000.0], 1000.0),
    # a first window of [15000, 40000] s ended not_converged: the free-time optimum (x7f
    # 0.71402) ends its last burn near 9200 s, below it (as leo-meo-45-late-window)
    "500N-inclined": ({"a_km": 7000.0, "e": 0.001, "i_deg": 28.5, "raan_deg": 10.0},
                      {"a_km": 9000.0, "e": 0.0, "i_deg": 35.0, "raan_deg": 10.0},
                      [5000.0, 30000.0], 500.0),
}
# leo-meo-45 with a window above its free-time optimum (10 425 s): the optimum in the window
# sits on its bound, where H != 0, which the free-time extremal test cannot accept
TRANSFERS["leo-meo-45-late-window"] = (*TRANSFERS["leo-meo-45"][:2], [11000.0, 13000.0], 1000.0)


def problem_file(name, spec, folder) -> str:
    o0, of, tf, thrust = spec
    doc = {"dynamics": "mee", "name": f"user-{name}", "initial_orbit": o0, "final_orbit": of,
           "spacecraft": {**SC, "max_thrust_n": thrust},
           "bounds": {**BOUNDS, "tf_s": tf}, "method": "auto"}
    path = os.path.join(folder, f"{name}.yaml")
    with open(path, "w") as fh:
        fh.write(schema.to_yaml(doc))
    return path


def elements(r, v, mu):
    """a [km], e, i [deg], RAAN [deg] of a Cartesian state (km, km/s)."""
    h = np.cross(r, v)
    e_vec = np.cross(v, h) / mu - r / np.linalg.norm(r)
    a = 1.0 / (2.0 / np.linalg.norm(r) - v @ v / mu)
    i = math.degrees(math.acos(h[2] / np.linalg.norm(h)))
    n = np.cross([0.0, 0.0, 1.0], h)
    raan = math.degrees(math.atan2(n[1], n[0])) % 360.0 if np.linalg.norm(n) > 1e-9 else 0.0
    return a, float(np.linalg.norm(e_vec)), i, raan


def check(path, d) -> dict:
    """The final orbit of the returned chi, re-propagated independently, against the target."""
    p = registry.load_problem_file(path)
    ref = _mee_reference({"parameters": d["parameters"], "tf_s": d["tf_s"]}, p)
    r, v, _ = ref.state(0, np.array([d["tf_s"]]))
    a, e, i, raan = elements(r[0], v[0], p.mu_km3_s2)
    f = p.final_orbit
    out = {"a_err_km": float(abs(a - f.a_km)), "e_err": float(abs(e - f.e)),
           "i_err_deg": float(abs(i - f.i_deg))}
    if f.i_deg > 1e-6:
        out["raan_err_deg"] = float(abs((raan - f.raan_deg + 180.0) % 360.0 - 180.0))
    out["ok"] = bool(out["a_err_km"] < 1.0 and out["e_err"] < 1e-4 and out["i_err_deg"] < 1e-3)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--only", default=None)
    args = ap.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cli = os.path.join(LIBEXEC, "orbit-opt")
    folder = tempfile.mkdtemp(prefix="paper000-user-")
    up = subprocess.Popen([cli, "up", "--evaluators", "2", "--record", os.path.join(folder, "runs")],
                          env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                          start_new_session=True)
    out = {}
    try:
        time.sleep(8)
        for name, spec in TRANSFERS.items():
            if args.only and name != args.only:
                continue
            path = problem_file(name, spec, folder)
            t0 = time.time()
            p = subprocess.run([cli, "request", path, "--timeout", str(args.timeout), "--json"],
                               env=env, capture_output=True, text=True)
            wall = time.time() - t0
            try:
                d = json.loads(p.stdout.strip().splitlines()[-1])
            except (IndexError, json.JSONDecodeError):
                out[name] = {"status": "no answer", "wall_s": round(wall, 1),
                             "stderr": p.stderr[-300:]}
                continue
            row = {"status": d["status"], "wall_s": round(wall, 1), "x7f": d.get("x7f"),
                   "tf_s": d.get("tf_s"), "error": d.get("error", "")[:200]}
            if d.get("parameters") and d.get("tf_s"):
                row["check"] = check(path, d)
            out[name] = row
            print(f"{name:24s} {row['status']:14s} {wall:6.1f} s  x7f {row['x7f']}  "
                  f"check {row.get('check')}", flush=True)
    finally:
        os.killpg(up.pid, signal.SIGINT)
        up.wait(30)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
