"""The optional initial impulse Delta v0 of a GTO departure (paper 001 sections 5.4.1-5.4.2:
chi0 = [omega; Delta v; u_(alpha, delta)] searched in step (1)), off by default; the kick is
at the GTO perigee and fixed for the NLP (chi stays (TOF, tau_s, tau_h))."""
import dataclasses
import math

import numpy as np
import pytest

from orbit_opt.cr3bp import EARTH_MOON, spiral, store
from orbit_opt.verify import cr3bp as check
from orbit_opt.verify.cr3bp import check_record
from orbit_opt.cr3bp.gto import GtoToHaloProblem
from orbit_opt.cr3bp.nlp import ChiEvaluator, Point
from orbit_opt.cr3bp.omega_search import search_omega
from orbit_opt.cr3bp.definition import from_definition, to_definition
from orbit_opt.cr3bp.problem import kick_direction

from cr3bp_reference import gto_def, problem_of, stored_gto, z_of
from cr3bp_reference import check_stored

C = EARTH_MOON
MU = C.mu
KM_S = C.time_s / C.length_km           # 1 km/s in L/TU
TAU_SHORT = 5.0                          # TU: a short spiral keeps the searches ~5 s


# ------------------------------------------------------------------------ off = as before

def test_kick_off_reproduces_todays_omega_definition_and_records():
    """The default problem (dv0_bounds_km_s = (0, 0), omega by step 1) gives the step (1)
    omega the stored solution records as its predecessor's; with the stored omega fixed,
    the stored departure and spiral blocks exactly; the catalogue definition as before plus
    omega in chi."""
    rec = stored_gto()
    p = GtoToHaloProblem(name=rec["problem"]["name"])
    assert p.dv0_bounds_km_s == (0.0, 0.0) and not p.kick and p.dv0_kick is None
    assert p.kick_value == (0.0, 0.0, 0.0) and p.departure_search() is None
    assert np.array_equal(p.start_state, p.gto_state)
    # the search itself, with the kick argument at its default, is today's
    r = search_omega(p.rp_lu, p.ra_lu, p.tau_max, MU, p.T, p.c)
    step1 = rec["previous"]["omega"] if rec["departure"].get("omega_in_chi") else \
        rec["departure"]["omega"]
    assert r.omega == step1 and p.omega_value == step1
    fixed = problem_of(rec)
    chi = np.array([rec["chi"][k] for k in fixed.chi_names])
    dep = fixed.departure_record(chi)
    assert dep["omega"] == rec["departure"]["omega"] and dep["state"] == rec["departure"]["state"]
    sp = fixed.spiral_record(chi)
    assert sp["state_end"] == rec["spiral"]["state_end"] and sp["state0"] == rec["spiral"]["state0"]
    # the mass by the dense spiral here, by the chi-departure propagation in the record
    assert sp["m_end_kg"] == pytest.approx(rec["spiral"]["m_end_kg"], rel=1e-14)
    d = to_definition(p)
    assert "dv0_bounds_km_s" not in d and "dv0_kick" not in d["departure"]
    assert "omega_in_chi" not in d
    from orbit_opt import catalogue
    cat = catalogue.builtin("paper001-gto-l1halo").to_dict()["definition"]
    assert "dv0_bounds_km_s" not in cat and cat == to_definition(
        GtoToHaloProblem(name="paper001-gto-l1halo", omega_in_chi=True))
    # an override of something else leaves the definition without the key
    assert "dv0_bounds_km_s" not in catalogue.builtin("paper001-gto-l1halo").with_overrides(
        ["search.seed=3"]).to_dict()["definition"]


# ------------------------------------------------------------------------- the kick itself

def test_perigee_kick_frame_is_the_circular_one_and_adds_exactly_the_impulse():
    rp, ra = (6378.137 + 400.0) / C.length_km, 42164.0 / C.length_km
    for om, al, de in ((0.7, 0.4, -0.3), (4.0, -2.5, 1.2)):
        u = spiral.gto_kick_direction(om, al, de)
        # the perigee frame is the circular frame with Omega = omega, i = 0, theta = 0
        assert np.allclose(u, kick_direction(om, 0.0, 0.0, al, de), atol=1e-15)
        s0 = spiral.gto_perigee_state(rp, ra, om, MU)
        s1 = spiral.gto_start_state(rp, ra, om, MU, 0.05 * KM_S, al, de)
        assert np.array_equal(s1[:3], s0[:3])
        assert np.linalg.norm(s1[3:6] - s0[3:6]) / KM_S == pytest.approx(0.05, rel=1e-13)
        r = s0[:3] + [MU, 0, 0]
        v = s0[3:6] + np.array([-r[1], r[0], 0.0])
        u_r, u_t = r / np.linalg.norm(r), v / np.linalg.norm(v)
        assert np.allclose(spiral.gto_kick_direction(om, 0, 0), u_t, atol=1e-15)
        assert np.allclose(spiral.gto_kick_direction(om, math.pi / 2, 0), u_r, atol=1e-15)
        assert np.allclose(spiral.gto_kick_direction(om, 0, math.pi / 2), [0, 0, 1], atol=1e-15)
    assert np.array_equal(spiral.gto_start_state(rp, ra, 0.7, MU, 0.0, 0.4, 0.1),
                          spiral.gto_perigee_state(rp, ra, 0.7, MU))


@pytest.fixture(scope="module")
def searched():
    """Step (1) with the kick on, at a short tau_max, with and without it."""
    off = GtoToHaloProblem(tau_max=TAU_SHORT)
    on = GtoToHaloProblem(tau_max=TAU_SHORT, dv0_bounds_km_s=(0.0, 0.08))
    return off, on, on.departure_search()


def test_kick_search_reaches_at_least_the_no_kick_energy_within_bounds(searched):
    off, on, r = searched
    om0, e0 = off.omega_search()[:2]
    assert (r.omega_no_kick, r.energy_no_kick) == (om0, e0)
    assert r.energy >= e0
    # a kick along the perigee velocity raises the end energy: strictly better than no kick
    assert r.energy > e0 + 0.1
    dv, al, de = on.kick_value
    assert 0.0 <= dv <= 0.08 and -math.pi <= al <= math.pi and -math.pi / 2 <= de <= math.pi / 2
    assert dv == pytest.approx(r.dv0_vu / KM_S, rel=1e-15)
    assert 0.0 <= on.omega_value < 2 * math.pi and on.omega_value == r.omega
    # the spiral starts from the perigee plus that kick, m = m0, and its end energy is r.energy
    assert np.array_equal(on.start_state, spiral.gto_start_state(
        on.rp_lu, on.ra_lu, r.omega, MU, r.dv0_vu, al, de))
    assert np.array_equal(on.spiral.state(0.0), np.r_[on.start_state, 1.0])
    e = spiral.final_energy(on.start_state, TAU_SHORT, MU, on.T, on.c)
    assert e == r.energy
    # no better point in a neighbourhood (the search's polish is a local maximum)
    for j, h in ((0, 1e-3), (1, 1e-3 * KM_S), (2, 1e-2), (3, 1e-2)):
        x = [r.omega, r.dv0_vu, al, de]
        for sgn in (-1, 1):
            y = list(x)
            y[j] += sgn * h
            if j == 1 and not 0.0 <= y[1] <= 0.08 * KM_S:
                continue
            assert spiral.final_energy(spiral.gto_start_state(on.rp_lu, on.ra_lu, y[0], MU,
                                                              *y[1:]),
                                       TAU_SHORT, MU, on.T, on.c) <= r.energy + 1e-12


def test_kick_at_a_given_omega_searches_only_the_kick(searched):
    off, _, _ = searched
    om = off.omega_search()[0]
    p = GtoToHaloProblem(tau_max=TAU_SHORT, omega=om, dv0_bounds_km_s=(0.0, 0.08))
    r = p.departure_search()
    assert p.omega_value == om and r.omega == om % (2 * math.pi)
    assert r.energy >= off.omega_search()[1] and 0.0 <= p.kick_value[0] <= 0.08
    rec = p.departure_record(np.zeros(3))
    assert rec["omega_given"] and "(dv0, alpha0, delta0) at the given omega" in \
        rec["omega_objective"]


def test_kick_record_fields(searched):
    _, on, r = searched
    d = on.departure_record(np.zeros(3))
    dv, al, de = on.kick_value
    assert d["state"] == list(on.start_state) and d["gto_perigee_state"] == list(on.gto_state)
    assert d["dv0_km_s"] == dv and d["dv0_direction"]["alpha0"] == al
    assert d["dv0_direction"]["unit"] == list(spiral.gto_kick_direction(r.omega, al, de))
    assert d["omega_energy"] == r.energy and d["omega_energy_no_kick"] == r.energy_no_kick
    assert not d["kick_given"] and on.spiral_record(np.array([0, 1.0, 0]))["state0"] == d["state"]
    assert on.spec()["dv0_bounds_km_s"] == [0.0, 0.08]


# --------------------------------------------------------------- records with a kick: checks

@pytest.fixture(scope="module")
def kicked_record():
    """The stored GTO extremal with a 1 cm/s kick (alpha0 0.3, delta0 0.2) at its perigee,
    given (dv0_kick), the leg's bang-bang solved from the stored costates (the spiral end
    moves by ~2000 km, out of Newton's reach from the stored costates: the leg is tracked
    there with the kick in chi, then solved with the kick given)."""
    rec = stored_gto()
    base = problem_of(rec)
    pb = dataclasses.replace(base, dv0_bounds_km_s=(0.0, 0.1), dv0_kick=(1e-5, 0.3, 0.2))
    chi = np.array([rec["chi"][k] for k in pb.chi_names])
    x0, xf, tof = pb.boundary(chi)
    assert np.max(np.abs(x0[:6] - base.boundary(chi)[0][:6])) > 1e-3     # it moved
    pk = dataclasses.replace(base, dv0_bounds_km_s=(0.0, 0.1), dv0_in_chi=True)
    leg = pb.leg_solver()
    r0 = leg.bang_bang(*base.boundary(chi), z_of(rec))
    tracked = ChiEvaluator(pk, leg=leg).track(np.r_[chi, 1e-5, 0.3, 0.2],
                                              Point(np.r_[chi, 0.0, 0.0, 0.0], r0))
    assert tracked.converged
    r = leg.bang_bang(x0, xf, tof, tracked.z)
    assert r.converged
    return pb, store.build_record(pb, chi, r)


def test_kicked_record_passes_the_checks(kicked_record):
    pb, rec = kicked_record
    dep = rec["departure"]
    assert dep["dv0_km_s"] == 1e-5 and dep["kick_given"]
    assert rec["spiral"]["state0"] == dep["state"] != dep["gto_perigee_state"]
    assert rec["problem"]["dv0_kick"] == [1e-5, 0.3, 0.2]
    assert check_record(rec) == []
    check_stored(rec)


def test_kicked_record_fails_when_the_kick_is_not_subtracted(kicked_record):
    pb, rec = kicked_record
    dep = rec["departure"]
    # without the kick fields the checker takes the kicked state for the perigee: it is not
    plain = {k: v for k, v in dep.items() if k not in ("dv0_km_s", "dv0_direction")}
    why = check_record(dict(rec, departure=plain))
    assert any("vis-viva" in w for w in why), why
    with pytest.raises(AssertionError):
        check_stored(dict(rec, departure=plain))
    # a wrong magnitude, a direction that is not its (alpha0, delta0), a missing pre-kick state
    bad = [dict(dep, dv0_km_s=2e-5),
           dict(dep, dv0_direction=dict(dep["dv0_direction"], alpha0=0.31)),
           {k: v for k, v in dep.items() if k != "gto_perigee_state"},
           dict(dep, gto_perigee_state=list(pb.start_state))]
    for d in bad:
        why = check._gto_perigee(dict(rec, departure=d))
        assert why, d
    assert check._gto_perigee(rec) == []


# ---------------------------------------------------------------------------- definitions

def _def(**edits):
    return gto_def(GtoToHaloProblem(name="user-gto-kick", dv0_bounds_km_s=(0.0, 0.1)), **edits)


def test_kick_definition_round_trip():
    d = _def()
    assert d["dv0_bounds_km_s"] == [0.0, 0.1] and "dv0_kick" not in d["departure"]
    p = from_definition(d)
    assert p.kick and p.dv0_bounds_km_s == (0.0, 0.1) and to_definition(p) == d
    assert p.chi_names == ("tof", "tau_s", "tau_h")             # the kick is not in chi
    g = _def(departure__dv0_kick=[0.05, 0.1, -0.2])
    q = from_definition(g)
    assert q.dv0_kick == (0.05, 0.1, -0.2) and to_definition(q) == g
    off = from_definition(_def(dv0_bounds_km_s=[0, 0]))
    assert not off.kick


def test_the_kick_can_be_switched_on_by_an_override():
    """`--set definition.dv0_bounds_km_s=0,0.06` on the catalogue's GTO case."""
    from orbit_opt import catalogue
    from orbit_opt.errors import ProblemError
    from orbit_opt.cr3bp.request import cr3bp_from_dict
    # the kick searched by step (1) fixes omega too: not with omega in chi
    with pytest.raises(ProblemError, match="definition.omega_in_chi"):
        catalogue.builtin("paper001-gto-l1halo").with_overrides(
            ["definition.dv0_bounds_km_s=0,0.06"])
    base = catalogue.builtin("paper001-gto-l1halo").with_overrides(
        ["definition.omega_in_chi=false"])
    on = base.with_overrides(["definition.dv0_bounds_km_s=0,0.06"])
    assert on.transfer.kick and on.transfer.dv0_bounds_km_s == (0.0, 0.06)
    assert on.to_dict()["definition"]["dv0_bounds_km_s"] == [0.0, 0.06]
    with pytest.raises(ProblemError, match="definition.dv0_bounds_km_s"):
        base.with_overrides(["definition.dv0_bounds_km_s=0,9"])
    # DefineProblem's path (problem_server -> convert -> cr3bp_from_dict)
    d = base.to_dict()
    d["name"] = d["definition"]["name"] = "user-gto-kick"
    d["definition"]["dv0_bounds_km_s"] = [0.0, 0.06]
    assert cr3bp_from_dict(d).transfer.kick
    d["definition"]["dv0_bounds_km_s"] = [0.06, 0.0]
    with pytest.raises(ProblemError, match="definition.dv0_bounds_km_s"):
        cr3bp_from_dict(d)


@pytest.mark.parametrize("value", [[-0.1, 0.2], [0.0, float("nan")], [0.3, 0.1], [0.0, 6.0],
                                   [0.2, 0.2], "fast", [0.1], None, [True, 1.0]])
def test_bad_kick_bounds_are_rejected_naming_the_field(value):
    with pytest.raises(ValueError, match="dv0_bounds_km_s"):
        from_definition(_def(dv0_bounds_km_s=value))
    if isinstance(value, list) and len(value) == 2:
        with pytest.raises(ValueError, match="dv0_bounds_km_s"):
            GtoToHaloProblem(dv0_bounds_km_s=tuple(value))


@pytest.mark.parametrize("edits, expect", [
    (dict(departure__dv0_kick=[0.05, 0.1]), "departure.dv0_kick"),
    (dict(departure__dv0_kick="fast"), "departure.dv0_kick"),
    (dict(departure__dv0_kick=[0.05, float("nan"), 0.0]), "departure.dv0_kick[1]"),
    (dict(departure__dv0_kick=[0.2, 0.0, 0.0]), "departure.dv0_kick[0]"),
    (dict(departure__dv0_kick=[-0.01, 0.0, 0.0]), "departure.dv0_kick[0]"),
    (dict(departure__dv0_kick=[0.05, 4.0, 0.0]), "departure.dv0_kick[1]"),
    (dict(departure__dv0_kick=[0.05, 0.0, 2.0]), "departure.dv0_kick[2]"),
    (dict(departure__dv0_kick=[0.05, 0.0, 0.0], dv0_bounds_km_s=[0.0, 0.0]),
     "departure.dv0_kick"),
])
def test_bad_given_kicks_are_rejected_naming_the_field(edits, expect):
    with pytest.raises(ValueError) as e:
        from_definition(_def(**edits))
    assert expect in str(e.value), str(e.value)
