"""A finished transfer in the field's formats: CCSDS OEM (KVN) and CSV.

    traj = samples(record)                 # re-propagate and sample (trajectory.Trajectory)
    write_oem(record, "x.oem")             # or write_oem(traj, ...); oem_text(traj)
    write_csv(record, "x.csv", frame="synodic")

`record` is a stored result record (orbit_opt/solutions/*.json, or what the pipeline returns:
a TransferResult's solution_json, or for paper 000 the result's parameters with its problem).
Modules: `frames` (epochs, frames, rotations), `trajectory` (arcs, sampling), `dynamics` (the
re-propagation per dynamics), `kvn` (the OEM writer), `table` (the CSV writer).

Conventions (the OEM says them again in COMMENT lines):
- Time: TDB. Paper 001's interplanetary records carry MJD2000 TDB epochs (JD = MJD2000 +
  2451544.5). Paper 000 and the CR3BP have no calendar: t = 0 (departure) is placed at
  `epoch` (default frames.DEFAULT_EPOCH, 2000-01-01T12:00:00 TDB = J2000.0).
- Frames: frames.FRAMES (EME2000 for paper 000; ICRF or EME2000, Sun-centred, for the
  interplanetary chains; for the CR3BP an Earth-centred inertial frame with the synodic axes
  at departure, or the synodic frame itself as CSV).
- Segments and sampling: trajectory.py.
"""
from __future__ import annotations

import math

from orbit_opt.views.export.dynamics import (
    cr3bp_source,
    mee_default_problem,
    mee_source,
    two_body_source,
)
from orbit_opt.views.export.frames import DEFAULT_EPOCH, FRAMES, ExportError, frame_of, ns_from_iso
from orbit_opt.views.export.kvn import oem_text
from orbit_opt.views.export.table import csv_text
from orbit_opt.views.export.trajectory import MAX_STEP_S, Trajectory, sample_leg

FORMATS = {"oem": oem_text, "csv": csv_text}
__all__ = ["DEFAULT_EPOCH", "ExportError", "FORMATS", "FRAMES", "Trajectory",
           "dynamics_of", "export_text", "samples", "trajectory_of", "write", "write_csv",
           "write_oem"]


def dynamics_of(record: dict) -> str:
    """The record's dynamics ("dynamics" key; none: paper 000's "mee")."""
    d = record.get("dynamics") or "mee"
    return "mee" if d == "mee_indirect" else d


def samples(record: dict, *, problem=None, frame: str | None = None,
            step_s: float | None = None, epoch: str | None = None,
            object_id: str | None = None) -> Trajectory:
    """Re-propagate a result record and sample it, arc by arc, in an export frame.

    Parameters
    ----------
    record : dict
        A stored result record of any dynamics.
    problem : Problem, optional
        Paper 000 only: the problem the record solves; default the built-in problem named
        by record["problem"].
    frame : str, optional
        A frames.FRAMES key of the record's dynamics; default its first.
    step_s : float, optional
        A uniform sampling step [s]; default adaptive (trajectory.py).
    epoch : str, optional
        Paper 000 and CR3BP: the departure's epoch, ISO TDB; default DEFAULT_EPOCH. The
        interplanetary records have their own epochs, so giving one is an error.
    object_id : str, optional
        OEM OBJECT_ID (e.g. the run id); default the problem's name.

    Returns
    -------
    Trajectory
        The arcs (one per OEM segment) with the conventions to state.

    Raises
    ------
    ExportError
        Naming the field or option that is wrong.
    """
    if not isinstance(record, dict):
        raise ExportError("record: not a JSON object")
    dyn = dynamics_of(record)
    fr = frame_of(dyn, frame)
    if step_s is not None and not (math.isfinite(step_s) and step_s > 0):
        raise ExportError(f"step_s: {step_s!r} must be a positive number of seconds")
    name = _name(record)
    if dyn == "two_body_cartesian":
        if epoch is not None:
            raise ExportError("epoch: interplanetary records carry their own epochs "
                              "(MJD2000 TDB); --epoch is for paper 000 and CR3BP transfers")
        src = two_body_source(record, fr)
    else:
        epoch0 = ns_from_iso(epoch if epoch is not None else DEFAULT_EPOCH)
        why = ("paper 000 problems have no calendar epoch" if dyn == "mee" else
               "CR3BP transfers have no calendar epoch")
        if dyn == "mee":
            if not isinstance(record.get("parameters"), dict):
                raise ExportError("record: neither a 'dynamics' key nor paper 000's "
                                  "'parameters': not a result record")
            problem = problem if problem is not None else mee_default_problem(name)
            if problem is None:
                raise ExportError(f"problem: {name!r} is not a built-in paper 000 problem; "
                                  f"give its problem file")
            src = mee_source(record, problem, epoch0)
        else:
            src = cr3bp_source(record, fr, epoch0)
        src.comments.insert(0, f"Epoch: {why}; the departure is placed at "
                               f"{epoch or DEFAULT_EPOCH} TDB ("
                               f"{'default, J2000.0' if epoch is None else 'as asked'}).")
    if record.get("status") not in (None, "success"):
        src.comments.insert(0, f"Run status {record['status']!r}: not a converged solution.")
    arcs = [a for k, leg in enumerate(src.legs)
            for a in sample_leg(leg, k, MAX_STEP_S[dyn], step_s)]
    return Trajectory(dyn, name, object_id or name, fr, src.epoch0_ns, src.native_time, arcs,
                      src.comments, step_s)


def _name(record: dict) -> str:
    p = record.get("problem")
    if isinstance(p, dict):                      # CR3BP records: the problem's spec
        p = p.get("name")
    return str(p or record.get("_file", "transfer")).strip() or "transfer"


def trajectory_of(record_or_traj, **sampling) -> Trajectory:
    """A Trajectory as given, or samples(record, **sampling)."""
    if isinstance(record_or_traj, Trajectory):
        return record_or_traj
    return samples(record_or_traj, **sampling)


def export_text(record_or_traj, fmt: str, **options) -> str:
    """The text of one format ("oem" or "csv") of a record or a Trajectory.

    Parameters
    ----------
    record_or_traj : dict or Trajectory
        A result record (sampled with samples(record, **options)) or a sampled Trajectory.
    fmt : str
        "oem" or "csv".
    **options
        samples()'s keywords, and for the OEM originator and creation_date (kvn.oem_text).

    Returns
    -------
    str

    Raises
    ------
    ExportError
        For an unknown format, or anything samples() or the writer refuses.
    """
    return _text(record_or_traj, fmt, options)[0]


def write(record_or_traj, path: str, fmt: str, **options) -> Trajectory:
    """Write one format of a record or Trajectory to path (export_text's arguments);
    returns the Trajectory written."""
    text, traj = _text(record_or_traj, fmt, options)
    with open(path, "w") as fh:
        fh.write(text)
    return traj


def write_oem(record_or_traj, path: str, **options) -> Trajectory:
    """write(record_or_traj, path, "oem", **options)."""
    return write(record_or_traj, path, "oem", **options)


def write_csv(record_or_traj, path: str, **options) -> Trajectory:
    """write(record_or_traj, path, "csv", **options)."""
    return write(record_or_traj, path, "csv", **options)


def _text(record_or_traj, fmt, options):
    if fmt not in FORMATS:
        raise ExportError(f"format: unknown {fmt!r}; expected one of {', '.join(FORMATS)}")
    options = dict(options)
    writer = {k: options.pop(k) for k in ("originator", "creation_date") if k in options}
    traj = trajectory_of(record_or_traj, **options)
    if fmt == "oem":
        return oem_text(traj, **writer), traj
    return csv_text(traj), traj
