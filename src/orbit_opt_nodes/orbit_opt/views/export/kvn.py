"""CCSDS Orbit Ephemeris Message, KVN (CCSDS 502.0-B-3), of a sampled transfer.

Header (CCSDS_OEM_VERS = 3.0, COMMENT lines with the conventions, CREATION_DATE in UTC,
ORIGINATOR), then one segment per arc: META_START, a COMMENT naming the arc, OBJECT_NAME,
OBJECT_ID, CENTER_NAME, REF_FRAME, TIME_SYSTEM, START_TIME, USEABLE_START_TIME,
USEABLE_STOP_TIME, STOP_TIME, INTERPOLATION = LAGRANGE, INTERPOLATION_DEGREE, META_STOP, and
the data lines "epoch x y z vx vy vz" [km, km/s]. Consecutive segments share their boundary
epoch (the switch or node instant), so the useable ranges touch without overlapping.

Numbers: epochs to 1 ns (exact integer arithmetic, frames.iso_from_ns), positions to 1e-6 km
and velocities to 1e-9 km/s in fixed point, below the sampling's interpolation error
(trajectory.py) and above double precision's resolution of heliocentric positions (~3e-8 km).
"""
from __future__ import annotations

from datetime import datetime, timezone

from orbit_opt.views.export.frames import ExportError, iso_from_ns
from orbit_opt.views.export.trajectory import (
    INTERPOLATION_DEGREE,
    MAX_STEP_S,
    POINTS_PER_REV,
    Trajectory,
)

VERSION = "3.0"
ORIGINATOR = "ORBIT_OPT"
POSITION_DECIMALS = 6      # km: 1 mm
VELOCITY_DECIMALS = 9      # km/s: 1 um/s
MAX_COMMENT = 120          # characters per COMMENT line (KVN lines stay short)


def _comment_lines(text: str) -> list[str]:
    """One COMMENT text as lines of at most MAX_COMMENT characters (split at spaces)."""
    words, lines, cur = text.split(), [], ""
    for w in words:
        if cur and len(cur) + 1 + len(w) > MAX_COMMENT:
            lines.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    return [f"COMMENT {ln}" for ln in lines + ([cur] if cur else [])]


def header_comments(traj: Trajectory) -> list[str]:
    """The conventions every reader needs: frame, time origin, sampling, then the source."""
    step = (f"uniformly every {traj.step_s:g} s" if traj.step_s else
            f"adaptively (steps of at most {MAX_STEP_S[traj.dynamics]:g} s and 1/"
            f"{POINTS_PER_REV} of the period of a circular orbit at the current distance from "
            f"each attracting body)")
    return [*traj.frame.comments,
            f"TIME_SYSTEM TDB; t = 0 (departure) at {iso_from_ns(traj.epoch0_ns)} TDB.",
            *traj.comments,
            f"One segment per arc (constant throttle, no state jump): segments end at every "
            f"switch and node. States sampled {step}, at least "
            f"{INTERPOLATION_DEGREE + 1} per segment."]


def oem_text(traj: Trajectory, originator: str = ORIGINATOR,
             creation_date: datetime | None = None) -> str:
    """The OEM (KVN) of a sampled transfer.

    Parameters
    ----------
    traj : Trajectory
        The sampled transfer (trajectory.Trajectory), in an inertial frame.
    originator : str, optional
        ORIGINATOR.
    creation_date : datetime, optional
        CREATION_DATE (UTC); default now.

    Returns
    -------
    str
        The message, lines ending in "\\n".

    Raises
    ------
    ExportError
        For a frame that is not inertial (the CR3BP's synodic frame: CSV only) or a
        trajectory without states.
    """
    if not traj.frame.oem:
        raise ExportError(f"frame: {traj.frame.key} is a rotating frame; OEM needs an "
                          f"inertial one (write it as CSV)")
    if not traj.arcs:
        raise ExportError("trajectory: no states to write")
    when = (creation_date or datetime.now(timezone.utc)).astimezone(timezone.utc)
    out = [f"CCSDS_OEM_VERS = {VERSION}"]
    for c in header_comments(traj):
        out += _comment_lines(c)
    out += [f"CREATION_DATE = {when.strftime('%Y-%m-%dT%H:%M:%S')}",
            f"ORIGINATOR = {originator}", ""]
    for i, arc in enumerate(traj.arcs):
        out += _segment(traj, i, arc)
    return "\n".join(out) + "\n"


def _segment(traj: Trajectory, i: int, arc) -> list[str]:
    epochs = [iso_from_ns(n) for n in traj.epochs_ns(arc)]
    f = traj.frame
    lines = ["META_START",
             *_comment_lines(f"Segment {i + 1} of {len(traj.arcs)}: {arc.label} (throttle "
                             f"{arc.throttle:g}), mass {arc.m_kg[0]:.6f} -> "
                             f"{arc.m_kg[-1]:.6f} kg."),
             f"OBJECT_NAME = {traj.name}", f"OBJECT_ID = {traj.object_id}",
             f"CENTER_NAME = {f.center}", f"REF_FRAME = {f.ref_frame}",
             f"TIME_SYSTEM = {traj.time_system}",
             f"START_TIME = {epochs[0]}", f"USEABLE_START_TIME = {epochs[0]}",
             f"USEABLE_STOP_TIME = {epochs[-1]}", f"STOP_TIME = {epochs[-1]}",
             "INTERPOLATION = LAGRANGE",
             f"INTERPOLATION_DEGREE = {min(INTERPOLATION_DEGREE, len(epochs) - 1)}",
             "META_STOP", ""]
    p, v = POSITION_DECIMALS, VELOCITY_DECIMALS
    for e, r, w in zip(epochs, arc.r_km, arc.v_km_s):
        lines.append(f"{e} {r[0]:.{p}f} {r[1]:.{p}f} {r[2]:.{p}f} "
                     f"{w[0]:.{v}f} {w[1]:.{v}f} {w[2]:.{v}f}")
    return lines + [""]
