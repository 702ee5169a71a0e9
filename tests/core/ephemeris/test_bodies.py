"""A problem's own bodies (orbit_opt.ephemeris.bodies): Keplerian elements against SPK kernels
written here by SPICE itself, the refusals (each naming its field), the catalogued small
bodies unchanged by the move onto the same code, and the bodies travelling with a definition
and a solution record to another process."""
from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
import threading
import uuid
from types import SimpleNamespace

import numpy as np
import pytest
import spiceypy
from spk_kernel import write_two_body_kernel

from orbit_opt.ephemeris import bodies, body_state, de421, small_bodies
from orbit_opt.interplanetary import store
from orbit_opt.interplanetary.problem import InterplanetaryProblem
from orbit_opt.interplanetary.request import two_body_from_dict
from orbit_opt.schema import FieldError

DAY = 86400.0
GM = 1.32712440041e11                  # km^3/s^2, JPL's heliocentric GM (Horizons)
# an Apollo-like orbit, J2000 ecliptic (a km, e, i, node, periapsis, mean anomaly deg)
A_KM, E, I_DEG, RAAN_DEG, ARGP_DEG, M0_DEG = 1.65e8, 0.21, 7.3, 80.5, 140.2, 33.0
EPOCH = 7000.0                         # MJD2000 TDB
NAIF_SAME, NAIF_GM = 2900001, 2900002
HALF_SPAN_DAYS = 400.0                 # the kernels cover EPOCH +- 400 d


def _unique(stem: str) -> str:
    """A body name no other test registers (the registry lives as long as the process)."""
    return f"{stem}-{uuid.uuid4().hex[:8]}"


def _elements(**kw) -> dict:
    el = dict(a_km=A_KM, e=E, i_deg=I_DEG, raan_deg=RAAN_DEG, argp_deg=ARGP_DEG,
              mean_anomaly_deg=M0_DEG, epoch_mjd2000=EPOCH, frame="ecliptic_j2000",
              gm_km3_s2=GM)
    el.update(kw)
    return el


def _write_kernel(path: str, naif_id: int, gm: float) -> None:
    """An SPK type 5 kernel of the orbit above, made by SPICE alone (spk_kernel), at GM gm."""
    write_two_body_kernel(path, naif_id, _elements(gm_km3_s2=gm), 400.0)


@pytest.fixture(scope="module")
def kernels(tmp_path_factory):
    d = tmp_path_factory.mktemp("kernels")
    same, gm = str(d / "same.bsp"), str(d / "gm.bsp")
    _write_kernel(same, NAIF_SAME, GM)
    _write_kernel(gm, NAIF_GM, GM * (1 + 1e-7))     # the same elements, GM 1e-7 higher
    text = d / "notes.bsp"
    text.write_text("not a kernel\n" * 20)
    return SimpleNamespace(dir=str(d), same=same, gm=gm, text=str(text))


def _definition(body: str, bodies_section: dict | None, t0=(6800.0, 6850.0),
                tof=(100.0, 200.0)) -> dict:
    d = {"name": "earth-to-own-body",
         "nodes": [{"type": "departure", "body": "earth", "vinf_km_s": 1.0},
                   {"type": "rendezvous", "body": body}],
         "spacecraft": {"m0_kg": 1500.0, "thrust_n": 0.3, "isp_s": 2500.0},
         "t0_bounds_mjd2000": list(t0), "tof_bounds_days": [list(tof)]}
    if bodies_section is not None:
        d["bodies"] = bodies_section
    return d


# --- elements against SPK ---------------------------------------------------------------------

def test_elements_and_kernel_agree_and_drift_as_two_body(kernels):
    el, spk, spk_gm = _unique("rock-el"), _unique("rock-spk"), _unique("rock-spk-gm")
    InterplanetaryProblem.from_dict(_definition(el, {el: {"elements": _elements()}}))
    InterplanetaryProblem.from_dict(_definition(spk, {
        spk: {"spk": {"path": kernels.same, "naif_id": NAIF_SAME}},
        spk_gm: {"spk": {"path": kernels.gm, "naif_id": NAIF_GM, "center_naif_id": 10}}}))
    n = math.sqrt(GM / A_KM ** 3)
    dn = math.sqrt(GM * (1 + 1e-7) / A_KM ** 3) - n
    for dt in (0.0, 365.25, -365.25):
        t = EPOCH + dt
        r, v, a = body_state(el, t)
        r1, v1, a1 = body_state(spk, t)
        # the same orbit: ~1e-8 km at the epoch (elements -> state, ours vs SPICE's conics and
        # SPICE's obliquity of ECLIPJ2000), ~1e-6 km a year away (type 5's blending)
        assert np.linalg.norm(r - r1) < (1e-6 if dt == 0 else 1e-5)
        assert np.linalg.norm(v - v1) < 1e-11
        # SPK bodies' acceleration is two-body with DE421's GM: 4e-13 from JPL's GM
        assert np.linalg.norm(a - a1) < 1e-12 * np.linalg.norm(a)
        # GM 1e-7 higher: the same ellipse run faster, |dr| = |v| / n * dn * dt to first order
        r2, _, _ = body_state(spk_gm, t)
        predicted = np.linalg.norm(v) / n * abs(dn) * abs(dt) * DAY
        if dt == 0:
            assert np.linalg.norm(r - r2) < 1e-6
        else:
            assert 40.0 < predicted < 60.0
            assert np.linalg.norm(r - r2) == pytest.approx(predicted, rel=1e-5)


def test_a_barycentric_kernel_is_referred_to_the_sun_through_de421(tmp_path):
    """A kernel relative to the SSB (centre 0), made of the elements' heliocentric states plus
    DE421's Sun (daily, Hermite type 13), gives the elements' heliocentric states back."""
    el, spk = _unique("rock-el"), _unique("rock-ssb")
    bodies.register(el, {"elements": _elements()})
    ts = EPOCH + np.arange(-50.0, 51.0)
    states = [np.concatenate([body_state(el, t)[k] + de421.planet_state("sun", t, "ssb")[k]
                              for k in (0, 1)]) for t in ts]
    path = str(tmp_path / "ssb.bsp")
    handle = spiceypy.spkopn(path, "orbit_opt test", 0)
    ets = (ts - 0.5) * DAY
    spiceypy.spkw13(handle, 2900003, 0, "J2000", ets[0], ets[-1], "ssb", 7, len(ts),
                    np.array(states), ets)
    spiceypy.spkcls(handle)
    bodies.register(spk, {"spk": {"path": path, "naif_id": 2900003, "center_naif_id": 0}})
    for t in (EPOCH, EPOCH + 0.5, EPOCH + 33.3):
        assert np.linalg.norm(body_state(spk, t)[0] - body_state(el, t)[0]) < 1e-5
        assert np.linalg.norm(body_state(spk, t)[1] - body_state(el, t)[1]) < 1e-11


def test_kernel_coverage_and_thread_safe_reads(kernels):
    name = _unique("rock-cov")
    bodies.register(name, {"spk": {"path": kernels.same, "naif_id": NAIF_SAME}})
    (lo, hi), = bodies.coverage(name)
    assert (lo, hi) == pytest.approx((EPOCH - HALF_SPAN_DAYS, EPOCH + HALF_SPAN_DAYS))
    bodies.check_span(name, EPOCH - 100.0, EPOCH + 100.0)
    with pytest.raises(bodies.EpochOutOfRange, match="coverage"):
        bodies.check_span(name, EPOCH, EPOCH + 500.0)
    with pytest.raises(bodies.EpochOutOfRange, match="SPK coverage"):
        body_state(name, EPOCH + 500.0)
    ts = np.linspace(EPOCH - 300.0, EPOCH + 300.0, 40)
    serial = [body_state(name, t)[0] for t in ts]
    out = {}

    def worker(k):
        out[k] = [body_state(name, t)[0] for t in ts]
    threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert all(np.array_equal(np.array(out[k]), np.array(serial)) for k in range(4))


def test_relative_kernel_path_is_taken_from_base_dir(kernels):
    name = _unique("rock-rel")
    d = _definition(name, {name: {"spk": {"path": "same.bsp", "naif_id": NAIF_SAME}}})
    pb = InterplanetaryProblem.from_dict(d, base_dir=kernels.dir)
    assert pb.bodies[name].spk.path == kernels.same
    assert pb.to_dict()["bodies"][name]["spk"]["path"] == kernels.same     # travels absolute
    assert InterplanetaryProblem.from_dict(json.loads(json.dumps(pb.to_dict()))) == pb


# --- refusals, each naming its field ----------------------------------------------------------

def _refused(d) -> FieldError:
    with pytest.raises(FieldError) as info:
        InterplanetaryProblem.from_dict(d)
    return info.value


@pytest.mark.parametrize("spk,field", [
    ({"path": "no/such/kernel.bsp", "naif_id": NAIF_SAME}, "spk.path"),
    ({"path": "TEXT", "naif_id": NAIF_SAME}, "spk.path"),                  # not an SPK
    ({"path": "SAME", "naif_id": 2099942}, "spk.naif_id"),                 # not in the kernel
    ({"path": "SAME", "naif_id": NAIF_SAME, "center_naif_id": 0}, "spk.center_naif_id"),
    ({"path": "SAME", "naif_id": NAIF_SAME, "center_naif_id": 301}, "spk.center_naif_id"),
    ({"path": "SAME"}, "spk.naif_id"),                                      # missing
])
def test_bad_kernels_are_refused(kernels, spk, field):
    name = _unique("comet")
    spk = dict(spk, path={"TEXT": kernels.text, "SAME": kernels.same}.get(spk["path"], spk["path"]))
    exc = _refused(_definition(name, {name: {"spk": spk}}))
    assert str(exc).startswith(f"bodies.{name}.{field}: "), str(exc)
    assert exc.path == ("bodies", name) + tuple(field.split("."))


def test_epochs_outside_the_kernel_coverage_are_refused(kernels):
    name = _unique("comet")
    d = _definition(name, {name: {"spk": {"path": kernels.same, "naif_id": NAIF_SAME}}},
                    t0=(7300.0, 7350.0), tof=(100.0, 200.0))      # arrival up to 7550 > 7400
    exc = _refused(d)
    assert str(exc).startswith(f"bodies.{name}.spk.path: "), str(exc)
    assert "coverage" in str(exc)


def test_an_id_held_by_two_kernels_is_refused(kernels, tmp_path):
    other = str(tmp_path / "copy.bsp")
    _write_kernel(other, NAIF_SAME, GM)
    a, b = _unique("rock-a"), _unique("rock-b")
    bodies.register(a, {"spk": {"path": kernels.same, "naif_id": NAIF_SAME}})
    exc = _refused(_definition(b, {b: {"spk": {"path": other, "naif_id": NAIF_SAME}}}))
    assert str(exc).startswith(f"bodies.{b}.spk.naif_id: "), str(exc)


@pytest.mark.parametrize("change,field", [
    ({"a_km": -1.0}, "elements.a_km"),
    ({"a_km": 0.0}, "elements.a_km"),
    ({"e": -0.1}, "elements.e"),
    ({"e": 1.0}, "elements.e"),
    ({"i_deg": 180.5}, "elements.i_deg"),
    ({"i_deg": -1.0}, "elements.i_deg"),
    ({"raan_deg": float("nan")}, "elements.raan_deg"),
    ({"gm_km3_s2": float("inf")}, "elements.gm_km3_s2"),
    ({"a_au": 1.1}, "elements.a_km"),                              # both a_au and a_km
    ({"a_km": None}, "elements"),                                  # neither
    ({"epoch_jd_tdb": 2458000.5}, "elements.epoch_mjd2000"),       # both epochs
    ({"mu_au3_d2": 2.9591220828e-4}, "elements.mu_au3_d2"),        # both GMs
    ({"au_km": 1.496e8}, "elements.au_km"),                        # an AU for nothing
    ({"frame": "galactic"}, "elements.frame"),
    ({"frame": None}, "elements.frame"),
    ({"color": "red"}, "elements.color"),                          # unknown field
    ({"epoch_mjd2000": EPOCH - 40000.0}, "elements.epoch_mjd2000"),   # > 100 years away
])
def test_unphysical_elements_are_refused(change, field):
    name = _unique("rock")
    el = {k: v for k, v in _elements(**change).items() if v is not None}
    exc = _refused(_definition(name, {name: {"elements": el}}))
    assert str(exc).startswith(f"bodies.{name}.{field}: "), str(exc)
    assert exc.path == ("bodies", name) + tuple(field.split("."))


def test_unknown_and_shadowing_and_conflicting_names_are_refused():
    name = _unique("rock")
    exc = _refused(_definition("vesta-2099", None))
    assert str(exc).startswith("nodes[1].body: ") and exc.path == ("nodes", 1, "body")
    exc = _refused(_definition(name, {name + "-other": {"elements": _elements()}}))
    assert str(exc).startswith("nodes[1].body: ")                  # declared another name
    exc = _refused(_definition("Mars", {"Mars": {"elements": _elements()}}))
    assert str(exc).startswith("bodies.Mars: ") and "DE421" in str(exc)
    exc = _refused(_definition(name, {name: {"elements": _elements()},
                                      name.upper(): {"elements": _elements()}}))
    assert str(exc).startswith(f"bodies.{name.upper()}: ")         # case-insensitive twins
    InterplanetaryProblem.from_dict(_definition(name, {name: {"elements": _elements()}}))
    InterplanetaryProblem.from_dict(_definition(name.upper(), {   # the same again: a no-op
        name.upper(): {"elements": _elements()}}))
    exc = _refused(_definition(name, {name: {"elements": _elements(e=0.3)}}))
    assert str(exc).startswith(f"bodies.{name}.elements.e: ") and "already registered" in str(exc)
    with pytest.raises(FieldError, match=rf"^bodies\.{name}\.elements\.e: "):
        bodies.register(name.title(), {"elements": _elements(e=0.3)}, ("bodies", name))
    apophis = dict(small_bodies._entry("apophis")["elements"])
    exc = _refused(_definition("apophis", {"apophis": {"elements": dict(apophis, e=0.3)}}))
    assert str(exc).startswith("bodies.apophis.elements.e: ") and "catalogued" in str(exc)
    # in the pipeline's envelope the same error comes under "definition."
    with pytest.raises(FieldError, match=r"^definition\.nodes\[1\]\.body: "):
        two_body_from_dict({"name": "earth-to-own-body", "dynamics": "two_body_cartesian",
                            "definition": _definition("vesta-2099", None)})


# --- the catalogue on the same code -----------------------------------------------------------

# body_state(name, t) at commit f6a7c11 (the ephemeris before the bodies registry: small_bodies
# .state's own Kepler solver), printed with repr: the move onto bodies.elements_state must
# not change a bit (the stored Apophis and GTOC3 solutions are checked against these states).
REFERENCE = {
    ("apophis", 4672.19): (
        (112459343.45353352, 30146814.31262553, 14051801.237081006),
        (-5.9648549903041435, 33.40080580879818, 12.264996817384917),
        (-9.253215159842255e-06, -2.4804960677526625e-06, -1.1561897503320584e-06)),
    ("1991 VG", 7146.1): (
        (20156521.27610716, -146062761.04343888, -65072810.11759206),
        (27.758701086280592, 3.44365741869462, 0.7855387814796543),
        (-6.389865560589018e-07, 4.630369465500677e-06, 2.062888246465588e-06)),
    ("2000 SG344", 10180.2): (
        (117555204.60263027, 74325425.39889139, 32109255.123050462),
        (-19.053141779677407, 22.285719227911642, 9.603611771741928),
        (-5.364423791948985e-06, -3.3917092969580115e-06, -1.4652490521886916e-06)),
}


@pytest.mark.parametrize("name,t", sorted(REFERENCE))
def test_catalogued_small_bodies_are_bit_identical(name, t):
    got = tuple(tuple(float(x) for x in part) for part in body_state(name, t))
    assert got == REFERENCE[(name, t)]
    assert tuple(tuple(float(x) for x in p) for p in small_bodies.state(name, t)) == got


def test_own_body_from_catalogue_elements_gives_the_catalogue_legs():
    """Earth -> a body declared with Apophis' catalogue elements under another name: the
    same problem and leg states as the catalogued "apophis"."""
    name = _unique("my-apophis")
    el = copy.deepcopy(small_bodies._entry("apophis")["elements"])
    own = InterplanetaryProblem.from_dict(_definition(name, {name: {"elements": el}},
                                                      t0=(4518.0, 5018.0), tof=(100.0, 300.0)))
    cat = InterplanetaryProblem.from_dict(_definition("apophis", None, t0=(4518.0, 5018.0),
                                                      tof=(100.0, 300.0)))
    assert own.to_dict()["bodies"] == {name: {"elements": el}}
    for t0, tof in ((4672.19, 200.58), (4900.0, 123.4)):
        a, b = own.leg_problem(t0, tof), cat.leg_problem(t0, tof)
        assert (a.r0_km, a.v0_body_km_s, a.rf_km, a.vf_km_s) == (
            b.r0_km, b.v0_body_km_s, b.rf_km, b.vf_km_s)


# --- bodies travel with the definition and the record -----------------------------------------

_FRESH = """
import json, sys
from orbit_opt.verify.interplanetary import check_record
from orbit_opt.ephemeris import bodies
rec = json.load(sys.stdin)
print(json.dumps({"registered_before": bodies.known(rec["nodes"][1]["body"]),
                  "problems": check_record(rec)}))
"""


def _in_fresh_process(rec: dict) -> dict:
    src = [p for p in sys.path if p.endswith("orbit_opt_nodes")]     # conftest's source tree
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(src + [os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", _FRESH], input=json.dumps(rec), env=env,
                         capture_output=True, text=True, timeout=60, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_record_carries_its_bodies_to_the_independent_check(kernels):
    """A coast along a body's own orbit (departure from it, rendezvous with it 150 days later)
    as store.solution_record writes it: a fresh process knows the body from the record only."""
    name = _unique("rock-rec")
    d = _definition(name, {name: {"elements": _elements()}}, t0=(6900.0, 6950.0),
                    tof=(100.0, 200.0))
    d["nodes"][0] = {"type": "departure", "body": name, "vinf_km_s": 0.0}
    d["mu_sun_km3_s2"] = GM                       # the elements' GM: the coast stays on them
    pb = InterplanetaryProblem.from_dict(d)
    t0, tof = 6920.0, 150.0
    r0, v0, _ = body_state(name, t0)
    # costates of a coast: rho = 1 - c |lambda_v| / m - lambda_m stays near 0.5 > 0
    sol = SimpleNamespace(x0=np.concatenate([r0, v0, [1500.0]]),
                          lambda0=np.array([0.0, 0.0, 0.0, 1e-6, 0.0, 0.0, 0.5]),
                          law="bang_bang", m_f_kg=1500.0, switch_times_s=[], residual_norm=0.0)
    rec = json.loads(json.dumps(store.solution_record(pb, t0, tof, sol)))
    assert rec["bodies"] == {name: {"elements": _elements()}}
    fresh = _in_fresh_process(rec)
    assert fresh == {"registered_before": False, "problems": []}
    without = {k: v for k, v in rec.items() if k != "bodies"}
    assert _in_fresh_process(without)["problems"][0].startswith("record unreadable")
