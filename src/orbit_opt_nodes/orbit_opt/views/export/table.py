"""The CSV table of a sampled transfer: one row per state, one header row naming the units.

Columns: epoch_tdb (ISO, TDB, 1 ns), t_s (from departure), the dynamics' own time (t_tu:
paper 000's or the CR3BP's time unit; t_mjd2000: TDB days), segment (the OEM segment, from 1),
leg (from 1), center, frame, x_km y_km z_km, vx_km_s vy_km_s vz_km_s, mass_kg,
thrust_x_n thrust_y_n thrust_z_n (in the same frame) and throttle (0 coast, 1 full thrust:
bang-bang). A switch or node instant has two rows, the end of one arc and the start of the
next, each with its own throttle and thrust.
"""
from __future__ import annotations

import io

from orbit_opt.views.export.frames import ExportError, iso_from_ns
from orbit_opt.views.export.trajectory import Trajectory


def columns(traj: Trajectory) -> list[str]:
    """The header row's names."""
    return ["epoch_tdb", "t_s", traj.native_time, "segment", "leg", "center", "frame",
            "x_km", "y_km", "z_km", "vx_km_s", "vy_km_s", "vz_km_s", "mass_kg",
            "thrust_x_n", "thrust_y_n", "thrust_z_n", "throttle"]


def csv_text(traj: Trajectory) -> str:
    """The CSV of a sampled transfer (module docstring), lines ending in "\\n".

    Raises
    ------
    ExportError
        For a trajectory without states.
    """
    if not traj.arcs:
        raise ExportError("trajectory: no states to write")
    buf = io.StringIO()
    buf.write(",".join(columns(traj)) + "\n")
    f = traj.frame
    for i, arc in enumerate(traj.arcs):
        u = int(round(arc.throttle))
        for ns, t, tn, r, v, m, th in zip(traj.epochs_ns(arc), arc.t_s, arc.t_native, arc.r_km,
                                          arc.v_km_s, arc.m_kg, arc.thrust_n):
            buf.write(f"{iso_from_ns(ns)},{t:.6f},{tn:.12f},{i + 1},{arc.leg + 1},{f.center},"
                      f"{f.ref_frame},{r[0]:.6f},{r[1]:.6f},{r[2]:.6f},{v[0]:.9f},{v[1]:.9f},"
                      f"{v[2]:.9f},{m:.9f},{th[0]:.9f},{th[1]:.9f},{th[2]:.9f},{u}\n")
    return buf.getvalue()
