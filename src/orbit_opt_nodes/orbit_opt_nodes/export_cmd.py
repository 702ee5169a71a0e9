"""`orbit-opt export RESULT|RUN.mcap --format oem|csv`: a finished transfer as a CCSDS OEM
(KVN) or CSV file, from a stored result record (JSON) or from a run's MCAP log alone.

The core is orbit_opt.views.export; this module only reads the input and the options:

    orbit-opt export runs/<run_id>.mcap --format oem --out transfer.oem
    orbit-opt export src/orbit_opt_nodes/orbit_opt/solutions/paper001-earth-mars.json \\
        --format csv --frame eme2000 --step-s 3600 --out mars.csv
    orbit-opt export gto.json --format csv --frame synodic          # CSV on stdout

An MCAP log gives its last /orbit_opt/result: a paper 001 result carries its record
(solution_json); a paper 000 result carries chi, and its problem comes from the log's
/orbit_opt/problems catalogue (else the built-in problem of that name, or --problem FILE).
Exit status: 0 written; 2 on bad input (one line on stderr naming what is wrong).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

from orbit_opt.errors import ProblemError

MCAP_MAGIC = b"\x89MCAP0\r\n"
HELP = "a finished transfer as a CCSDS OEM (KVN) or CSV file"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The export options (shared by the sub-command and `python -m`)."""
    p.add_argument("input", metavar="RESULT|RUN.mcap",
                   help="a stored result record (JSON) or a finished run's MCAP log")
    p.add_argument("--format", required=True, metavar="oem|csv",
                   help="oem: CCSDS 502.0-B-3 KVN, one segment per arc; csv: one row per "
                        "state with mass, thrust and throttle")
    p.add_argument("--out", default="-", metavar="FILE",
                   help="output file (default -: standard output)")
    p.add_argument("--frame", default=None,
                   help="mee: eme2000; two_body_cartesian: icrf (default) | eme2000; cr3bp: "
                        "inertial (default) | synodic (CSV only)")
    p.add_argument("--step-s", type=float, default=None, metavar="S",
                   help="sample every S seconds (default: adaptive, interpolation error "
                        "below 1 cm)")
    p.add_argument("--epoch", default=None, metavar="YYYY-MM-DDThh:mm:ss",
                   help="paper 000 and CR3BP: the departure's TDB epoch (default "
                        "J2000.0, 2000-01-01T12:00:00)")
    p.add_argument("--problem", default=None, metavar="FILE",
                   help="paper 000: the problem file the record solves (default: the log's "
                        "catalogue or the built-in problem of its name)")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the `export` sub-command to an argparse subparsers object (run() handles it)."""
    p = subparsers.add_parser("export", help=HELP, description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    p.set_defaults(fn=run)
    return p


class InputError(Exception):
    """An input that cannot be exported (the message names what)."""


def _is_mcap(path: str) -> bool:
    with open(path, "rb") as fh:
        return fh.read(8) == MCAP_MAGIC


def _read_json(path: str) -> dict:
    try:
        with open(path) as fh:
            rec = json.load(fh)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not JSON ({exc})") from None
    if not isinstance(rec, dict):
        raise InputError(f"{path}: not a result record (a JSON object)")
    return rec


def read_mcap(path: str):
    """(record, paper 000 problem or None, run id) of the last result in a run log.

    Raises
    ------
    InputError
        No result in the log, or a result without a transfer.
    """
    from . import common  # ROS modules: only an MCAP input needs them
    from .convert import problem_from_msg, result_to_dict
    from .runlog import LogError, read_messages
    result, catalog = None, None
    try:
        for topic, _, msg, _, _ in read_messages(
                path, topics=[f"{common.NS}/result", f"{common.NS}/problems"]):
            if topic == f"{common.NS}/result":
                result = msg
            else:
                catalog = msg
    except LogError as exc:
        raise InputError(str(exc)) from None
    if result is None:
        raise InputError(f"{path}: no result in this log (the run has not finished)")
    rec = result_to_dict(result)
    if not result.solution_json and not rec["parameters"]:
        why = f"status {rec['status']}" + (f": {rec['error']}" if rec["error"] else "")
        raise InputError(f"{path}: the result of run {result.run_id} holds no transfer ({why})")
    problem = None
    if not result.solution_json and catalog is not None:
        for p in catalog.problems:
            if p.name == result.problem:
                # the problem the run solved: the catalogue's, with the run's overrides
                problem = problem_from_msg(p).with_overrides(list(result.overrides))
    return rec, problem, result.run_id


def load_input(path: str, problem_file: str | None = None):
    """(record, paper 000 problem or None, OBJECT_ID or None) of a record file or run log.

    Raises
    ------
    InputError
        A missing or unreadable file, or a log without a finished transfer.
    """
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    if _is_mcap(path):
        rec, problem, run_id = read_mcap(path)
        object_id = f"run-{run_id}" if run_id else None
    else:
        rec, problem, object_id = _read_json(path), None, None
    if problem_file is not None:
        from orbit_opt.registry import load_problem_file
        problem = load_problem_file(problem_file)
    return rec, problem, object_id


def run(args) -> int:
    """The export sub-command; 0 when written, 2 on bad input (one line on stderr)."""
    from orbit_opt.views import export  # the core, only when exporting: `orbit-opt up` stays quick
    try:
        fmt = (args.format or "").lower()
        if fmt not in export.FORMATS:
            raise InputError(f"--format: unknown {args.format!r}; expected one of "
                             f"{', '.join(export.FORMATS)}")
        rec, problem, object_id = load_input(args.input, args.problem)
        if rec.get("status") not in (None, "success"):
            print(f"orbit-opt export: warning: run status {rec['status']!r}, not a converged "
                  f"solution", file=sys.stderr)
        traj = export.samples(rec, problem=problem, frame=args.frame, step_s=args.step_s,
                              epoch=args.epoch, object_id=object_id)
        text = export.export_text(traj, fmt)
        if args.out == "-":
            sys.stdout.write(text)
        else:
            with open(args.out, "w") as fh:
                fh.write(text)
    except (InputError, export.ExportError, ProblemError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"orbit-opt export: error: {msg}", file=sys.stderr)
        return 2
    where = sys.stderr if args.out == "-" else sys.stdout
    print(f"wrote {args.out if args.out != '-' else 'stdout'}: {fmt}, {len(traj.arcs)} "
          f"segments, {traj.n_states} states, {traj.name} ({traj.dynamics}) in "
          f"{traj.frame.ref_frame}", file=where)
    return 0


def main(argv=None) -> int:
    """`python -m orbit_opt_nodes.export_cmd ...`: the sub-command on its own."""
    ap = argparse.ArgumentParser(prog="orbit-opt export", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(ap)
    return run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
