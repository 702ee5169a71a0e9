"""`orbit-opt export` from a run's MCAP log alone (orbit_opt_nodes.export_cmd).

The logs are written here with the recorder's own writer (runlog.RunLogWriter) from the
messages a run publishes (the result, the problem catalogue), so no ROS graph is started; the
CLI glue runs in a subprocess as `python -m orbit_opt_nodes.export_cmd`. What it writes must
be what the core writes for the stored record (the export of the run = the export of its
result), apart from CREATION_DATE and OBJECT_ID.
"""
import os
import subprocess
import sys

import numpy as np
import pytest
import rosutil
from paths import ROOT
from rclpy.serialization import serialize_message

from orbit_opt import solutions
from orbit_opt.equinoctial.problem import PARAMETER_NAMES
from orbit_opt.views import export
from orbit_opt.views.export.dynamics import mee_default_problem
from orbit_opt_msgs import msg as M
from orbit_opt_nodes import common, convert, export_cmd
from orbit_opt_nodes.runlog import RunLogWriter

SRC = os.path.join(ROOT, "src", "orbit_opt_nodes")
RESULT, PROBLEMS = f"{common.NS}/result", f"{common.NS}/problems"


def _log(path, messages):
    """An MCAP run log of (topic, message) pairs, as the recorder writes it."""
    w = RunLogWriter(str(path))
    for k, (topic, msg) in enumerate(messages):
        pkg, name = type(msg).__module__.split(".")[0], type(msg).__name__
        w.write(topic, f"{pkg}/msg/{name}", serialize_message(msg), 1_000_000 * (k + 1),
                qos=common.LATCHED)
    w.close()
    return path


def _paper001_log(path, name="paper001-earth-mars"):
    rec = solutions.stored(name)
    leg = rec["legs"][0]
    chi = [leg["t0_mjd2000"], leg["t1_mjd2000"] - leg["t0_mjd2000"]]
    r = convert.record_to_result(rec, chi, run_id="4242", problem=name, status=0, error="",
                                 evaluations=1, generations=1, wall_time_s=1.0, stamp=None,
                                 method="multistep")
    return _log(path, [(RESULT, r)]), rec


def _paper000_log(path):
    """A paper 000 run of a problem the built-in catalogue does not know ("my-500N", the
    500 N case renamed): only the log's catalogue can give its definition."""
    rec = solutions.stored("paper000-500N")
    p = mee_default_problem("paper000-500N")
    pm = convert.problem_to_msg(p)
    pm.name = "my-500N"
    r = M.TransferResult(run_id="4343", problem="my-500N", status=0, tf_s=rec["tf_s"],
                         x7f=rec["x7f"], parameter_names=list(PARAMETER_NAMES),
                         parameters=[rec["parameters"][n] for n in PARAMETER_NAMES])
    return _log(path, [(PROBLEMS, M.ProblemCatalog(problems=[pm])), (RESULT, r)]), rec, p


def _cli(*args):
    env = rosutil.ros_env({"PYTHONPATH": os.pathsep.join(
        [SRC] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])})
    return subprocess.run([sys.executable, "-m", "orbit_opt_nodes.export_cmd", *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=120)


def _body(text):
    """The message without the lines that name the moment or the run."""
    return [ln for ln in text.splitlines()
            if not ln.startswith(("CREATION_DATE", "OBJECT_ID"))]


def test_paper001_log_exports_the_same_oem_and_csv_as_its_record(tmp_path):
    log, rec = _paper001_log(tmp_path / "run.mcap")
    r = _cli(log, "--format", "oem", "--out", tmp_path / "x.oem")
    assert r.returncode == 0, r.stderr
    assert "6 segments" in r.stdout
    text = (tmp_path / "x.oem").read_text()
    assert "OBJECT_ID = run-4242" in text
    want = export.export_text(rec, "oem")
    assert _body(text) == _body(want)
    r = _cli(log, "--format", "csv", "--frame", "eme2000", "--step-s", "86400")
    assert r.returncode == 0, r.stderr
    assert r.stdout == export.export_text(rec, "csv", frame="eme2000", step_s=86400.0)
    assert "wrote stdout" in r.stderr


def test_paper000_log_takes_its_problem_from_the_logged_catalogue(tmp_path):
    log, rec, problem = _paper000_log(tmp_path / "run.mcap")
    r = _cli(log, "--format", "oem", "--out", tmp_path / "x.oem", "--epoch",
             "2024-03-01T00:00:00")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "x.oem").read_text()
    want = export.export_text(rec, "oem", problem=problem, epoch="2024-03-01T00:00:00")
    got, ref = _body(text), _body(want)
    assert len(got) == len(ref)
    for a, b in zip(got, ref):       # the same states; OBJECT_NAME is the logged problem's
        assert a == b or (a, b) == ("OBJECT_NAME = my-500N", "OBJECT_NAME = paper000-500N")
    assert "START_TIME = 2024-03-01T00:00:00.000000000" in text


def test_a_log_without_a_result_and_bad_options_exit_2_with_one_line(tmp_path):
    conv = M.Convergence(run_id="1", generation=0, best_j_mod=1.0)
    log = _log(tmp_path / "running.mcap", [(f"{common.NS}/convergence", conv)])
    r = _cli(log, "--format", "oem")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "no result in this log" in r.stderr


@pytest.mark.parametrize("make, args, words", [
    ("paper001", ["--format", "xml"], "--format: unknown 'xml'"),
    ("paper001", ["--format", "oem", "--frame", "synodic"], "not a frame of two_body_cartesian"),
    ("failed", ["--format", "csv"], "holds no transfer (status failed: diverged)"),
    ("truncated", ["--format", "oem"], "truncated or corrupt"),
    ("missing", ["--format", "oem"], "no such file"),
])
def test_bad_inputs_are_named_on_one_line(tmp_path, capsys, make, args, words):
    path = tmp_path / "run.mcap"
    if make == "paper001":
        _paper001_log(path)
    elif make == "failed":
        _log(path, [(RESULT, M.TransferResult(run_id="9", problem="paper000-500N", status=3,
                                              error="diverged"))])
    elif make == "truncated":
        _paper001_log(tmp_path / "full.mcap")
        data = (tmp_path / "full.mcap").read_bytes()
        path.write_bytes(data[: len(data) // 2])
    assert export_cmd.main([str(path), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("orbit-opt export: error: ") and words in err


def test_add_parser_wires_the_subcommand(tmp_path):
    import argparse
    log, rec = _paper001_log(tmp_path / "run.mcap")
    ap = argparse.ArgumentParser(prog="orbit-opt")
    export_cmd.add_parser(ap.add_subparsers(dest="cmd", required=True))
    args = ap.parse_args(["export", str(log), "--format", "csv", "--out", str(tmp_path / "x.csv")])
    assert args.fn(args) == 0
    rows = (tmp_path / "x.csv").read_text().splitlines()
    m = np.array([float(r.split(",")[13]) for r in rows[1:]])
    assert m[0] == rec["spacecraft"]["m0_kg"] and m[-1] == pytest.approx(rec["m_f_kg"], abs=1e-6)
