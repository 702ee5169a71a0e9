"""What several studies share: the repository root, and the stored GTO -> L1 halo solution's
problem and leg unknowns (copied from tests/test_cr3bp_gto.py's _problem_of and _z_of, so
that no study imports a test module)."""
from __future__ import annotations

import os

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def problem_of(rec):
    """The GtoToHaloProblem of a stored gto-l1halo record (its omega fixed)."""
    from orbit_opt.cr3bp.gto import GtoToHaloProblem
    from orbit_opt.spacecraft import Spacecraft
    d = rec["problem"]
    sc = rec["spacecraft"]
    return GtoToHaloProblem(spacecraft=Spacecraft(sc["m0_kg"], sc["thrust_n"], sc["isp_s"]),
                            perigee_altitude_km=d["perigee_altitude_km"],
                            apogee_radius_km=d["apogee_radius_km"],
                            omega=rec["departure"]["omega"], tau_max=d["tau_max"],
                            tof_days=tuple(d["tof_days"]), segments=d["segments"])


def z_of(rec):
    """The leg's unknowns of a stored record: leg 0's lambda0, then (x0, lambda0) of every
    further segment, with lambda0[:6] and the mass divided by m0."""
    m0 = rec["spacecraft"]["m0_kg"]
    parts = []
    for k, leg in enumerate(rec["legs"]):
        lam = np.array(leg["lambda0"], float)
        lam[:6] /= m0
        if k == 0:
            parts.append(lam)
        else:
            x = np.array(leg["x0"], float)
            x[6] /= m0
            parts.append(np.concatenate([x, lam]))
    return np.concatenate(parts)
