"""The report's CR3BP geometry: a GTO record's spiral is drawn (it ends where the leg
starts) and the thrust profile shows it before the leg."""
import json
import os
from types import SimpleNamespace

import numpy as np
import pytest

from orbit_opt.views import scene
from orbit_opt.cr3bp import store


def _gto():
    path = store.solution_path("gto-l1halo")
    if not os.path.exists(path):
        pytest.skip(f"{path} not stored")
    return store.load("gto-l1halo")


def test_spiral_curve_ends_at_the_leg_start():
    rec = _gto()
    t, pts = scene.spiral_curve(rec)
    L = rec["length_unit_km"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(rec["spiral"]["duration"])
    assert np.allclose(pts[0], np.array(rec["spiral"]["state0"][:3]) * L)
    end = np.array(rec["legs"][0]["x0"][:3]) * L
    # km: drawn at rtol 1e-10 (1.2 km off after the stored 13.14 TU spiral)
    assert np.linalg.norm(pts[-1] - end) < 5.0
    # the spiral climbs from the GTO perigee (6778 km from the Earth's centre) outwards
    earth = np.array([-rec["mu"] * L, 0.0, 0.0])
    r = np.linalg.norm(pts - earth, axis=1)
    assert r[0] == pytest.approx(6378.137 + 400.0, abs=1.0)
    assert r[-1] > 5 * r[0]


def test_scene_without_spiral_has_no_powered_curve():
    path = store.solution_path("l1halo-l2halo")
    if not os.path.exists(path):
        pytest.skip(f"{path} not stored")
    items = scene.cr3bp_scene(store.load("l1halo-l2halo"))
    assert items["powered"] == [] and len(items["curves"]) == 2


def test_report_draws_the_spiral_and_its_thrust(tmp_path, monkeypatch):
    from orbit_opt.views import plots
    from orbit_opt_nodes import report
    rec = _gto()
    seen = {}
    real_synodic, real_profile = plots.synodic, plots.thrust_profile

    def synodic(path, r_km, throttle, items, title=""):
        seen["powered"] = items["powered"]
        return real_synodic(path, r_km, throttle, items, title)

    def profile(path, t, u, marks, title=""):
        seen["t"], seen["u"], seen["marks"] = t, u, marks
        return real_profile(path, t, u, marks, title)
    monkeypatch.setattr(plots, "synodic", synodic)
    monkeypatch.setattr(plots, "thrust_profile", profile)
    files = report._paper001_figures(SimpleNamespace(solution_json=json.dumps(rec)),
                                     str(tmp_path), "gto")
    assert os.path.getsize(files["trajectory"]) > 10000
    assert os.path.getsize(files["thrust"]) > 5000
    assert len(seen["powered"]) == 1
    day = rec["time_unit_s"] / 86400.0
    assert seen["t"][0] == pytest.approx(-rec["spiral"]["duration"] * day)
    assert seen["u"][:2] == [1.0, 1.0] and seen["marks"][0] == ("spiral end", 0.0)
