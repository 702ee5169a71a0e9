"""What the pipeline's messages need from a paper 001 stored-solution record, per dynamics:
total time of flight [s], switch times [s from departure], the parameter names and values
of chi, and the frame of its samples. One table keyed by the record's "dynamics", so the
message conversion (orbit_opt_nodes.convert) holds no dynamics-specific code."""
from __future__ import annotations

from dataclasses import dataclass

from orbit_opt.constants import DAY_S


@dataclass
class RecordView:
    tf_s: float
    switch_s: list            # from departure
    parameter_names: list
    frame: str                # scene.FRAMES key of the samples' r_km


def _two_body(rec, chi):
    t0 = rec["legs"][0]["t0_mjd2000"]
    n = 0 if chi is None else len(chi)
    return RecordView((rec["legs"][-1]["t1_mjd2000"] - t0) * DAY_S,
                      [(t - t0) * DAY_S for t in rec.get("switch_times_mjd2000", [])],
                      ["t0_mjd2000"] + [f"tof{k + 1}_days" for k in range(n - 1)], "sun_icrf")


def _cr3bp(rec, chi):
    tu = rec["time_unit_s"]
    leg = rec["legs"][0]
    # chi in internal units: TOF and phases in TU, angles in rad (cr3bp.problems)
    names = [f"{k}_tu" if k.startswith(("tof", "tau")) else f"{k}_rad" for k in rec["chi"]]
    return RecordView((leg["t1"] - leg["t0"]) * tu, [t * tu for t in rec["switch_times"]],
                      names, "earth_moon_synodic")


VIEWS = {"two_body_cartesian": _two_body, "cr3bp": _cr3bp}


def view(rec: dict, chi=None) -> RecordView:
    return VIEWS[rec.get("dynamics", "two_body_cartesian")](rec, chi)
