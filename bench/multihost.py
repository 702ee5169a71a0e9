"""Multi-host figures (issues 13 and 25): the scenarios of tests/ros/test_multihost.py in
network namespaces, with their measured times (every node on the multihost mode's Fast DDS
profile, src/orbit_opt_nodes/config/fastdds_lossy_links.xml), then the loss cases again with
Fast DDS's defaults.

  sudo python bench/multihost.py        (root: it makes network namespaces)

Figures per case: time from link down to `waiting_for_evaluators`, from link restore to the
run leaving it, wall times on one host and across hosts (0 % and 10 % loss with 100 ms
delay). Last line: JSON.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(extra_env: dict, select: str | None = None) -> list[dict]:
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "figures.jsonl")
        env = dict(os.environ, MULTIHOST_FIGURES=out, **extra_env)
        cmd = [sys.executable, "-m", "pytest", "-q", os.path.join(ROOT, "tests", "ros", "test_multihost.py")]
        if select:
            cmd += ["-k", select]
        r = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
        print(r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr[-2000:], file=sys.stderr)
        if r.returncode:
            raise SystemExit(f"tests failed:\n{r.stdout[-4000:]}")
        with open(out) as fh:
            return [json.loads(line) for line in fh]


def main():
    figures = run({})
    for f in run({"MULTIHOST_FASTDDS_PROFILE": ""}, select="loss"):
        f["case"] += ", Fast DDS defaults"
        figures.append(f)
    for f in figures:
        print(json.dumps(f), file=sys.stderr)
    print(json.dumps({"cases": figures}))


if __name__ == "__main__":
    main()
