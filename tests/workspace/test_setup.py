"""Issue 2: set-up is idempotent (a second run with nothing changed does not rebuild)."""
import os
import subprocess
import time

from paths import ROOT


def test_second_setup_run_does_not_rebuild():
    marker = os.path.join(ROOT, "ros_ws", "install", "orbit_opt_msgs", "share", "orbit_opt_msgs",
                          "package.xml")
    before = os.stat(marker).st_mtime_ns
    t0 = time.time()
    out = subprocess.run(["bash", os.path.join(ROOT, "scripts", "setup.sh")], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "venv up to date" in out.stdout
    assert "build up to date" in out.stdout
    assert os.stat(marker).st_mtime_ns == before
    assert time.time() - t0 < 60   # generous: guards against a silent full rebuild


def test_setup_reports_unsupported_python_in_one_line(tmp_path):
    fake = tmp_path / "python3.9"
    fake.write_text("#!/bin/sh\necho 3.9\n")
    fake.chmod(0o755)
    out = subprocess.run(["bash", os.path.join(ROOT, "scripts", "setup.sh")], cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, "PYTHON": str(fake)})
    assert out.returncode != 0
    lines = [l for l in out.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and "unsupported" in lines[0] and "3.11" in lines[0]
