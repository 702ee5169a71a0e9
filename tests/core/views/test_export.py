"""The OEM (KVN) and CSV exports of the stored solutions, read back with an independent reader
(the PyPI `oem` package, astropy epochs) and checked against independent re-propagations:
scipy's DOP853 on equations typed in the tests (tests/support/two_body_reference.py,
cr3bp_reference.py; paper 000: the same extremal in Cartesian coordinates, below), never the
heyoka systems the export uses.

Each state of the OEM and the 8-point Lagrange interpolation (the OEM's INTERPOLATION_DEGREE
7) at the midpoint of every sampling interval must agree with the reference within the case's
tolerance (POS_TOL_KM, VEL_TOL_KM_S); measured figures are in the report of this change.
"""
import csv

import erfa
import numpy as np
import pytest
from astropy.time import Time
from export_reference import read_oem, reference
from scipy.interpolate import BarycentricInterpolator

from orbit_opt import solutions
from orbit_opt.views import export
from orbit_opt.views.export import frames
from orbit_opt.views.export.dynamics import mee_default_problem

DAY_S = 86400.0
MJD2000_JD = 2451544.5
CASES = ["paper000-500N", "paper001-earth-mars", "paper001-earth-venus",
         "paper001-l1halo-l2halo", "paper001-circular-l1halo", "paper001-gto-l1halo"]
# agreement with the independent re-propagation, of the states and of the interpolated
# midpoints; measured worst cases (km, km/s): paper000-500N 2.0e-6, 2.1e-9; earth-mars 8.2e-6,
# 2.0e-9; earth-venus 4.7e-6, 1.8e-9; l1halo-l2halo 1.6e-6, 1.7e-9; circular-l1halo 2.2e-6,
# 2.4e-9; gto-l1halo 6.8e-4, 3.6e-8 (the 60-revolution spiral: DOP853 at 1e-13 against heyoka).
# The OEM prints positions to 1e-6 km and velocities to 1e-9 km/s.
POS_TOL_KM = {"paper000-500N": 2e-5, "paper001-earth-mars": 1e-4, "paper001-earth-venus": 1e-4,
              "paper001-l1halo-l2halo": 2e-5, "paper001-circular-l1halo": 2e-5,
              "paper001-gto-l1halo": 5e-3}
VEL_TOL_KM_S = {"paper000-500N": 2e-8, "paper001-earth-mars": 2e-8,
                "paper001-earth-venus": 2e-8, "paper001-l1halo-l2halo": 2e-8,
                "paper001-circular-l1halo": 2e-8, "paper001-gto-l1halo": 3e-7}
CENTER_FRAME = {"mee": ("EARTH", "EME2000"), "two_body_cartesian": ("SUN", "ICRF"),
                "cr3bp": ("EARTH", "EARTH_MOON_INERTIAL_T0")}


def _record(name):
    base, _, k = name.partition(".")
    return solutions.stored(base, int(k or 0))


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _spacecraft(rec):
    """(m0 kg, m_f kg, T_max N) of a record."""
    if export.dynamics_of(rec) == "mee":
        sc = mee_default_problem(rec["problem"]).spacecraft
        return sc.initial_mass_kg, rec["x7f"] * sc.initial_mass_kg, sc.max_thrust_n
    sc = rec["spacecraft"]
    return sc["m0_kg"], rec["m_f_kg"], sc["thrust_n"]


def _departure(rec, epoch0):
    if export.dynamics_of(rec) == "two_body_cartesian":
        return Time(MJD2000_JD, rec["legs"][0]["t0_mjd2000"], format="jd", scale="tdb")
    return Time(epoch0, format="isot", scale="tdb")


def _lagrange_midpoints(t, y):
    """8-point Lagrange interpolation of y (n, k) at the midpoints of t's intervals."""
    mids = 0.5 * (t[1:] + t[:-1])
    out = []
    for j, tm in enumerate(mids):
        i0 = min(max(0, j - 3), len(t) - 8)
        w = slice(i0, i0 + 8)
        out.append(BarycentricInterpolator(t[w] - tm, y[w])(0.0))
    return mids, np.array(out)


# ------------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module", params=CASES)
def case(request, tmp_path_factory):
    name = request.param
    rec = _record(name)
    tmp = tmp_path_factory.mktemp(name)
    traj = export.samples(rec)
    export.write_oem(traj, str(tmp / "x.oem"))
    export.write_csv(traj, str(tmp / "x.csv"))
    return name, rec, traj, tmp, reference(rec)


# ---------------------------------------------------------------------------------- tests

def test_oem_header_and_metadata_per_dynamics(case):
    name, rec, traj, tmp, _ = case
    o, segs = read_oem(tmp / "x.oem")
    text = (tmp / "x.oem").read_text().splitlines()
    assert text[0] == "CCSDS_OEM_VERS = 3.0" and o.version == "3.0"
    assert o.header["ORIGINATOR"] == "ORBIT_OPT" and "CREATION_DATE" in o.header
    center, ref_frame = CENTER_FRAME[export.dynamics_of(rec)]
    assert len(segs) == len(traj.arcs) >= 2
    for meta, ep, _, _ in segs:
        assert meta["CENTER_NAME"] == center and meta["REF_FRAME"] == ref_frame
        assert meta["TIME_SYSTEM"] == "TDB" and meta["INTERPOLATION"] == "LAGRANGE"
        assert meta["INTERPOLATION_DEGREE"] == 7 and len(ep) >= 8
        assert meta["OBJECT_NAME"] == traj.name and meta["OBJECT_ID"]
        # START/STOP are the first and last states (the reader keeps metadata epochs to 1 us)
        assert abs((ep[0] - Time(meta["START_TIME"], scale="tdb")).sec) < 1e-6
        assert abs((ep[-1] - Time(meta["STOP_TIME"], scale="tdb")).sec) < 1e-6
        assert np.all(np.diff((ep - ep[0]).sec) > 0)
    # segments touch: each starts where the previous stopped (a switch or a node)
    for (_, a, _, _), (_, b, _, _) in zip(segs[:-1], segs[1:]):
        assert abs((b[0] - a[-1]).sec) < 1e-8
    dep = _departure(rec, export.DEFAULT_EPOCH)
    assert abs((segs[0][1][0] - dep).sec) < 1e-6
    if export.dynamics_of(rec) == "cr3bp":     # the non-standard frame is defined in COMMENTs
        assert any("EARTH_MOON_INERTIAL_T0 is not a SANA frame" in ln for ln in text)


def test_oem_states_and_interpolation_match_independent_propagation(case):
    name, rec, traj, tmp, ref = case
    _, segs = read_oem(tmp / "x.oem")
    dep = _departure(rec, export.DEFAULT_EPOCH)
    worst = {"state_pos": 0.0, "state_vel": 0.0, "interp_pos": 0.0, "interp_vel": 0.0}
    for meta, ep, r, v in segs:
        t = (ep - dep).sec
        k = ref.leg_of(0.5 * (t[0] + t[-1]))
        rr, vr, _ = ref.state(k, t)
        worst["state_pos"] = max(worst["state_pos"], np.max(np.abs(r - rr)))
        worst["state_vel"] = max(worst["state_vel"], np.max(np.abs(v - vr)))
        mids, yi = _lagrange_midpoints(t, np.hstack([r, v]))
        rm, vm, _ = ref.state(k, mids)
        worst["interp_pos"] = max(worst["interp_pos"], np.max(np.abs(yi[:, :3] - rm)))
        worst["interp_vel"] = max(worst["interp_vel"], np.max(np.abs(yi[:, 3:] - vm)))
    print(f"\n{name}: {traj.n_states} states, {len(segs)} segments; worst |OEM - reference|: "
          + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))
    assert max(worst["state_pos"], worst["interp_pos"]) < POS_TOL_KM[name], worst
    assert max(worst["state_vel"], worst["interp_vel"]) < VEL_TOL_KM_S[name], worst


def test_csv_columns_mass_throttle_and_thrust(case):
    name, rec, traj, tmp, ref = case
    head, rows = read_csv(tmp / "x.csv")
    native = "t_mjd2000" if export.dynamics_of(rec) == "two_body_cartesian" else "t_tu"
    assert head == ["epoch_tdb", "t_s", native, "segment", "leg", "center", "frame", "x_km",
                    "y_km", "z_km", "vx_km_s", "vy_km_s", "vz_km_s", "mass_kg", "thrust_x_n",
                    "thrust_y_n", "thrust_z_n", "throttle"]
    col = {h: i for i, h in enumerate(head)}
    num = np.array([[float(r[col[h]]) for h in head[1:5] + head[7:]] for r in rows])
    t_s, seg, m, thrust, u = num[:, 0], num[:, 2], num[:, 10], num[:, 11:14], num[:, 14]
    _, segs = read_oem(tmp / "x.oem")
    assert len(rows) == sum(len(s[1]) for s in segs)
    oem_r = np.vstack([s[2] for s in segs])
    assert np.array_equal(num[:, 4:7], oem_r)                 # the same states as the OEM
    assert rows[0][0] == frames.iso_from_ns(traj.epoch0_ns) and t_s[0] == 0.0
    # mass: m0 at departure, non-increasing, the record's m_f at arrival
    m0, m_f, t_max = _spacecraft(rec)
    assert m[0] == pytest.approx(m0, abs=1e-9)
    assert m[-1] == pytest.approx(m_f, abs=1e-6)
    step, same = np.diff(m), np.diff(seg) == 0
    assert np.all(step[same] <= 1e-9)
    # across a shooting node, each segment re-propagated from its own start: the joins hold
    # to 1e-8 of the state (the independent check's node tolerance; 6e-8 kg measured on the
    # GTO's 910.39 kg record)
    assert np.all(step[~same] <= 1e-8 * m0)
    # throttle is 0 or 1, |thrust| = throttle T_max, and the mass flows only when it is 1
    assert set(np.unique(u)) == {0.0, 1.0}
    assert np.allclose(np.linalg.norm(thrust, axis=1), u * t_max, rtol=1e-9, atol=1e-9)
    for s in np.unique(seg):
        sel = seg == s
        dm = np.diff(m[sel])
        assert np.all(dm < 0) if u[sel][0] == 1.0 else np.allclose(dm, 0.0, atol=1e-9)
    # thrust along the reference's primer vector (-lambda_v, or the spiral's velocity)
    worst = 0.0
    for s in np.unique(seg):
        sel = (seg == s) & (u == 1.0)
        if not np.any(sel):
            continue
        tt = t_s[sel]
        k = ref.leg_of(0.5 * (tt[0] + tt[-1]))
        d = ref.state(k, tt)[2]
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        worst = max(worst, np.max(np.abs(thrust[sel] / t_max - d)))
    assert worst < 1e-6, worst


def test_interplanetary_epochs_are_the_records_mjd2000_tdb():
    rec = _record("paper001-earth-venus")
    traj = export.samples(rec)
    # every node epoch is a segment boundary, at its MJD2000 TDB to the resolution of float64
    # seconds since departure (15 ns after three years), plus 2 ns of rounding
    starts = {traj.epochs_ns(a)[0] for a in traj.arcs}
    t_dep = rec["legs"][0]["t0_mjd2000"]
    for nd in rec["nodes"][:-1]:
        want = frames.ns_from_mjd2000(nd["t_mjd2000"])
        resolution_ns = 2e9 * np.spacing((nd["t_mjd2000"] - t_dep) * 86400.0)
        assert min(abs(want - s) for s in starts) <= 2 + resolution_ns
    iso = frames.iso_from_ns(frames.ns_from_mjd2000(rec["legs"][0]["t0_mjd2000"]))
    t = Time(iso, format="isot", scale="tdb")
    assert (t - Time(MJD2000_JD, format="jd", scale="tdb")).to_value("day") == pytest.approx(
        rec["legs"][0]["t0_mjd2000"], abs=1e-11)
    with pytest.raises(export.ExportError, match="epoch"):
        export.samples(rec, epoch="2020-01-01T00:00:00")


def test_eme2000_is_icrf_turned_by_the_frame_bias(tmp_path):
    rec = _record("paper001-earth-mars")
    icrf, eme = export.samples(rec, step_s=10 * DAY_S), export.samples(
        rec, frame="eme2000", step_s=10 * DAY_S)
    rb = erfa.bp00(2451545.0, 0.0)[0]                 # SOFA's frame bias, GCRS -> J2000
    assert np.allclose(frames.frame_bias_matrix(), rb, rtol=0, atol=1e-15)
    for a, b in zip(icrf.arcs, eme.arcs):
        assert np.max(np.abs(a.r_km @ rb.T - b.r_km)) < 1e-6
        assert np.max(np.abs(a.thrust_n @ rb.T - b.thrust_n)) < 1e-12
    export.write_oem(eme, str(tmp_path / "e.oem"))
    _, segs = read_oem(tmp_path / "e.oem")
    assert {m["REF_FRAME"] for m, *_ in segs} == {"EME2000"}
    assert {m["CENTER_NAME"] for m, *_ in segs} == {"SUN"}
    # the bias is ~17 km at 1 AU: the two frames are not the same numbers
    assert np.max(np.abs(icrf.arcs[0].r_km - eme.arcs[0].r_km)) > 1.0


def test_cr3bp_synodic_csv_matches_the_reference_and_is_not_an_oem(tmp_path):
    rec = _record("paper001-l1halo-l2halo")
    ref = reference(rec, frame="synodic")
    export.write_csv(rec, str(tmp_path / "s.csv"), frame="synodic")
    head, rows = read_csv(tmp_path / "s.csv")
    col = {h: i for i, h in enumerate(head)}
    assert {r[col["frame"]] for r in rows} == {"EARTH_MOON_SYNODIC"}
    assert {r[col["center"]] for r in rows} == {"EARTH-MOON BARYCENTER"}
    t = np.array([float(r[col["t_s"]]) for r in rows])
    r_km = np.array([[float(r[col[k]]) for k in ("x_km", "y_km", "z_km")] for r in rows])
    t_tu = np.array([float(r[col["t_tu"]]) for r in rows])
    assert np.allclose(t_tu, t / rec["time_unit_s"], rtol=0, atol=1e-11)
    assert np.max(np.abs(r_km - ref.state(0, t)[0])) < 1e-4
    with pytest.raises(export.ExportError, match="rotating frame"):
        export.write_oem(rec, str(tmp_path / "s.oem"), frame="synodic")


def test_epoch_option_places_the_departure_and_bad_options_are_named(tmp_path):
    rec = _record("paper001-l1halo-l2halo")
    traj = export.samples(rec, epoch="2031-07-04T06:30:00.25", step_s=7200.0)
    export.write_oem(traj, str(tmp_path / "x.oem"))
    _, segs = read_oem(tmp_path / "x.oem")
    assert abs((segs[0][1][0] - Time("2031-07-04T06:30:00.25", scale="tdb")).sec) < 1e-9
    # a uniform step: every interval at most step_s, equal inside an arc
    for a in traj.arcs:
        dt = np.diff(a.t_s)
        assert np.all(dt <= 7200.0 + 1e-6) and np.allclose(dt, dt[0], rtol=1e-9)
    for kw, what in (({"frame": "icrf"}, "frame"), ({"epoch": "2031-13-01T00:00:00"}, "epoch"),
                     ({"epoch": "July 4"}, "epoch"), ({"step_s": -1.0}, "step_s")):
        with pytest.raises(export.ExportError, match=what):
            export.samples(rec, **kw)
    with pytest.raises(export.ExportError, match="format"):
        export.export_text(traj, "xml")


def test_a_record_with_the_wrong_problem_or_a_smooth_law_is_refused():
    rec = _record("paper000-500N")
    with pytest.raises(export.ExportError, match="not a solution of this problem"):
        export.samples(rec, problem=mee_default_problem("paper000-global"))
    with pytest.raises(export.ExportError, match="x7f"):
        export.samples(dict(rec, x7f=0.2))
    with pytest.raises(export.ExportError, match="not a built-in"):
        export.samples(dict(rec, problem="my-own-problem"))
    with pytest.raises(export.ExportError, match="not a result record"):
        export.samples({"hello": 1})
    with pytest.raises(export.ExportError, match="malformed"):
        export.samples(dict(_record("paper001-l1halo-l2halo"), mu="heavy"))
    tb = _record("paper001-earth-mars")
    tb["legs"] = [dict(tb["legs"][0], control="fuel_exp")]
    with pytest.raises(export.ExportError, match="bang-bang"):
        export.samples(tb)
    with pytest.raises(export.ExportError, match="mass"):
        export.samples(dict(_record("paper001-earth-mars"), m_f_kg=1300.0))


def test_gtoc3_stays_fill_the_gaps_between_legs():
    rec = _record("paper001-gtoc3")
    traj = export.samples(rec, step_s=5 * DAY_S)
    arcs = traj.arcs
    for a, b in zip(arcs[:-1], arcs[1:]):         # contiguous coverage, positions continuous
        assert b.t_s[0] == pytest.approx(a.t_s[-1], abs=1e-6)
        assert np.max(np.abs(b.r_km[0] - a.r_km[-1])) < 1e-2
    stays = [a for a in arcs if a.label.startswith("stay at")]
    assert [a.label.split(", ")[0] for a in stays] == [
        "stay at 1991 VG", "stay at 2001 GP2", "stay at 2000 SG344"]
    assert all(a.throttle == 0.0 and np.ptp(a.m_kg) == 0.0 for a in stays)
    # the Earth gravity assist is a velocity jump between two segments
    ga = rec["nodes"][2]["t_mjd2000"]
    k = next(i for i, a in enumerate(arcs) if abs(a.t_native[-1] - ga) < 1e-9)
    assert np.linalg.norm(arcs[k + 1].v_km_s[0] - arcs[k].v_km_s[-1]) > 0.1
