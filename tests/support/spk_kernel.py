"""SPK kernels written by SPICE alone, for the tests of a problem's own bodies: type 5
(SPICE propagates two-body between the states it holds) from states of SPICE's own conic
propagator, so nothing of orbit_opt's Kepler solver is in them."""
import math

import numpy as np
import spiceypy

DAY_S = 86400.0


def write_two_body_kernel(path: str, naif_id: int, elements: dict, half_span_days: float,
                          step_days: float = 10.0) -> None:
    """An SPK type 5 kernel of a Keplerian orbit given as a problem file's `elements` section
    with a_km, epoch_mjd2000, gm_km3_s2 and frame ecliptic_j2000: states every step_days over
    the epoch +- half_span_days, from conics in ECLIPJ2000 rotated to J2000 by pxform."""
    assert elements["frame"] == "ecliptic_j2000"
    et0 = (elements["epoch_mjd2000"] - 0.5) * DAY_S       # MJD2000 0 is JD 2451544.5 (TDB)
    a, e, gm = elements["a_km"], elements["e"], elements["gm_km3_s2"]
    elts = np.array([a * (1 - e), e, *(math.radians(elements[k]) for k in (
        "i_deg", "raan_deg", "argp_deg", "mean_anomaly_deg")), et0, gm])
    rot = spiceypy.pxform("ECLIPJ2000", "J2000", et0)
    n = int(round(half_span_days / step_days))
    ets = et0 + np.arange(-n, n + 1) * step_days * DAY_S
    states = []
    for et in ets:
        s = spiceypy.conics(elts, et)
        states.append(np.concatenate([rot @ s[:3], rot @ s[3:]]))
    handle = spiceypy.spkopn(path, "orbit_opt test", 0)
    spiceypy.spkw05(handle, naif_id, 10, "J2000", ets[0], ets[-1], "two-body", gm, len(ets),
                    np.array(states), ets)
    spiceypy.spkcls(handle)
