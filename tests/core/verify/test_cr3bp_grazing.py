"""The independent CR3BP check (cr3bp/check.py) on an extremal whose switching function grazes
zero: a thrust arc of 6.9e-4 TU (~4 min) where an arc is being born. Right after a switch rho
is zero to round-off, and without the guard DOP853's event search read that noise as the next
crossing and switched back at once: it lost the arc and rejected a correct record (found on
the L1 -> L2 search with seed 7, 2026-12-15)."""
import json
import os

import numpy as np

from orbit_opt.verify import cr3bp as check

from paths import DATA


def _rec():
    with open(os.path.join(DATA, "cr3bp_grazing_arc.json")) as f:
        return json.load(f)


def test_grazing_arc_is_kept_and_the_record_accepted():
    rec = _rec()
    y, sw, _ = check.propagate_legs(rec)
    assert len(sw) == len(rec["switch_times"]) == 6
    # the short arc: on at 0.37457, off 6.9e-4 TU later
    assert abs(sw[2] - sw[1] - 6.87e-4) < 1e-5
    assert np.max(np.abs(np.subtract(sw, rec["switch_times"]))) < check.SWITCH_TOL_TU
    assert check.check_record(rec) == []


def test_without_the_guard_the_arc_is_lost(monkeypatch):
    monkeypatch.setattr(check, "SWITCH_GUARD_TU", 0.0)
    y, sw, _ = check.propagate_legs(_rec())
    assert sw[2] - sw[1] < 1e-12          # switched straight back
    assert check.check_record(_rec())     # and the record is (wrongly) rejected


def test_a_tampered_grazing_record_is_still_rejected():
    rec = _rec()
    rec["legs"][0]["lambda0"][3] *= 1.0 + 1e-6
    assert check.check_record(rec)
