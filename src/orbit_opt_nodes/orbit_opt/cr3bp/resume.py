"""A stored CR3BP record (store.py's format) back into its problem and the leg's shooting
unknowns, so that a study or the NLP can resume from it without re-running the route (as
interplanetary/resume.py does for two-body chains)."""
from __future__ import annotations

import numpy as np

from orbit_opt.cr3bp.gto import GtoToHaloProblem
from orbit_opt.spacecraft import Spacecraft


def gto_problem(rec: dict, fixed_omega: bool = False) -> GtoToHaloProblem:
    """The GtoToHaloProblem of a stored GTO -> halo record: omega in chi if the record's was,
    else (or with fixed_omega) omega fixed at the record's.

    Parameters
    ----------
    rec : dict
        A record of store.load (departure type "gto").
    fixed_omega : bool, optional
        The fixed-omega problem even for an omega-in-chi record (chi = its first three
        components: the same transfer).

    Returns
    -------
    GtoToHaloProblem
        Its spacecraft (kg, N, s), perigee altitude and apogee radius [km], omega [rad],
        spiral tau_max [TU], TOF bounds [d] and leg segments.
    """
    d = rec["problem"]
    sc = rec["spacecraft"]
    # omega in chi: chi carries it (the record's departure omega is chi's)
    om = dict(omega_in_chi=True, omega_bounds=tuple(d["omega_bounds"])) \
        if d.get("omega_in_chi") and not fixed_omega else dict(omega=rec["departure"]["omega"])
    return GtoToHaloProblem(spacecraft=Spacecraft(sc["m0_kg"], sc["thrust_n"], sc["isp_s"]),
                            perigee_altitude_km=d["perigee_altitude_km"],
                            apogee_radius_km=d["apogee_radius_km"], tau_max=d["tau_max"],
                            tof_days=tuple(d["tof_days"]), segments=d["segments"], **om)


def unknowns(rec: dict) -> np.ndarray:
    """The leg's shooting unknowns z of a stored record.

    Parameters
    ----------
    rec : dict
        A record of store.load: legs with x0 [L, L/TU, kg] and lambda0 (kg-scaled).

    Returns
    -------
    ndarray
        Leg 0's lambda0, then (x0, lambda0) of every further segment, with lambda0[:6] and
        the mass divided by m0 [kg] (the solver's mass unit).
    """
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
