"""The GTO perigee kick in chi (GtoToHaloProblem dv0_in_chi = True): chi = (TOF, tau_s, tau_h,
dv0_km_s, alpha0, delta0), the NLP moves the kick with the costate gradient; the kick's
columns of d x0 / d chi are central differences of the spiral propagation."""
import dataclasses
import math

import numpy as np
import pytest
from cr3bp_reference import check_stored, problem_of, stored_gto, z_of

from orbit_opt.cr3bp import EARTH_MOON, spiral, store
from orbit_opt.cr3bp.definition import from_definition, to_definition
from orbit_opt.cr3bp.gto import GtoToHaloProblem
from orbit_opt.cr3bp.nlp import ChiEvaluator, optimise_tr
from orbit_opt.verify.cr3bp import check_record

C = EARTH_MOON
KM_S = C.time_s / C.length_km           # 1 km/s in L/TU
STORED_M_F = 902.3656                   # kg, the step-(1) omega's no-kick optimum (rounded down)


@pytest.fixture(scope="module")
def lifted():
    """The stored no-kick solution lifted to the kick-in-chi mode with dv0 = 0 (its omega
    given), the bang-bang re-solved from its costates."""
    rec = stored_gto()
    base = problem_of(rec)
    pk = dataclasses.replace(base, dv0_bounds_km_s=(0.0, 0.1), dv0_in_chi=True)
    chi3 = np.array([rec["chi"][k] for k in base.chi_names])
    chi = np.r_[chi3, 0.0, 0.0, 0.0]
    r = pk.leg_solver().bang_bang(*pk.boundary(chi), z_of(rec))
    assert r.converged
    return rec, base, pk, chi, r


# ------------------------------------------------------------------------ off = as before

def test_off_by_default_and_with_the_kick_fixed(lifted):
    rec, base, pk, chi, r = lifted
    assert not base.dv0_in_chi and base.chi_names == ("tof", "tau_s", "tau_h")
    fixed = dataclasses.replace(base, dv0_bounds_km_s=(0.0, 0.1), dv0_kick=(0.0, 0.0, 0.0))
    assert fixed.chi_names == ("tof", "tau_s", "tau_h") and not fixed.chi_kick
    assert "dv0_in_chi" not in to_definition(fixed) and "dv0_in_chi" not in fixed.spec()
    assert "dv0_in_chi" not in to_definition(base)
    # the mode: six names, the circular case's kick bounds
    assert pk.chi_names == ("tof", "tau_s", "tau_h", "dv0_km_s", "alpha0", "delta0")
    assert np.array_equal(pk.lower()[:3], base.lower())
    assert np.array_equal(pk.upper()[:3], base.upper())
    assert list(pk.lower()[3:]) == [0.0, -math.pi, -math.pi / 2]
    assert list(pk.upper()[3:]) == [0.1, math.pi, math.pi / 2]
    assert pk.departure_search() is None and pk.omega_value == base.omega_value


def test_a_zero_kick_gives_the_no_kick_boundary_and_m_f(lifted):
    rec, base, pk, chi, r = lifted
    x0, xf, tof = pk.boundary(chi)
    b0, bf, bt = base.boundary(chi[:3])
    assert len(x0) == 7 and np.max(np.abs(x0 - b0)) < 1e-12
    assert np.array_equal(xf, bf) and tof == bt
    assert r.m_f * 1000.0 == pytest.approx(rec["m_f_kg"], abs=1e-6)
    # any direction with dv0 = 0 is the same start
    assert np.array_equal(pk.boundary(np.r_[chi[:3], 0.0, 1.0, -0.5])[0], x0)


# --------------------------------------------------------------- boundary_jacobian columns

@pytest.mark.parametrize("kick", [(0.0, 0.0, 0.0), (0.03, 0.3, -0.2), (0.08, -2.0, 1.0)])
def test_kick_columns_match_differences_of_boundary(lifted, kick):
    rec, base, pk, chi0, r = lifted
    chi = np.r_[chi0[:3], kick]
    d0, df, dt = pk.boundary_jacobian(chi)
    assert d0.shape == (7, 6) and df.shape == (6, 6) and dt.shape == (6,)
    assert np.array_equal(d0[6, 3:], np.zeros(3))          # the mass does not see the kick
    assert np.array_equal(df[:, 3:], np.zeros((6, 3))) and np.array_equal(dt[3:], np.zeros(3))
    # differences of boundary() with other steps than the problem's own
    for j, h in ((1, 1e-6), (3, 3e-8), (4, 3e-6), (5, 3e-6)):
        cp, cm = chi.copy(), chi.copy()
        cp[j] += h
        cm[j] -= h
        fd = (pk.boundary(cp)[0] - pk.boundary(cm)[0]) / (2 * h)
        scale = max(1.0, np.max(np.abs(d0[:, j])))
        assert np.max(np.abs(fd - d0[:, j])) < 1e-4 * scale, (j, fd, d0[:, j])
    if kick[0] == 0.0:
        assert np.array_equal(d0[:, 4:6], np.zeros((7, 2)))
    else:
        assert np.max(np.abs(d0[:6, 4])) > 1e-3 and np.max(np.abs(d0[:6, 5])) > 1e-3
    # the dv0 column is per km/s: 1 km/s is KM_S L/TU
    assert np.max(np.abs(d0[:6, 3])) > 10.0


# ---------------------------------------------------------------------- costate gradient

def test_costate_gradient_matches_tracked_differences_at_a_zero_kick(lifted):
    rec, base, pk, chi, r = lifted
    ev = ChiEvaluator(pk, leg=pk.leg_solver())
    g = ev.costate_gradient(chi, r)
    m0 = pk.spacecraft.m0_kg
    # the chi-(TOF, tau_s, tau_h) part is the no-kick problem's
    g3 = ChiEvaluator(base, leg=base.leg_solver()).costate_gradient(chi[:3], r)
    assert np.allclose(g[:3], g3, rtol=1e-6, atol=1e-12)
    # at dv0 = 0 the direction does not matter: exactly 0
    assert g[4] == 0.0 and g[5] == 0.0
    # kg per m/s prograde: +4.2 at the step-(1) omega's optimum (902.37 kg), +0.33, +0.34
    # and -0.16 at omega-in-chi ones (910.26, 910.39, 909.14 kg); never flat
    assert abs(g[3] * m0 / 1000.0) > 0.01
    p0 = ev.add(chi, r)
    fd, one_sided = np.zeros(6), set()
    for j, h in ((3, 1e-7), (4, 1e-3), (5, 1e-3), (1, 1e-6)):
        cp, cm = chi.copy(), chi.copy()
        cp[j] += h
        cm[j] -= h
        rp, rm = ev.track(cp, p0), ev.track(cm, p0)
        if not (rp.converged and rm.converged):
            # the stored point may sit where a thrust arc is about to be born (the NLP
            # stopped at that kink): the derivative on the side the family continues to
            assert rp.converged or rm.converged
            fd[j] = (rp.m_f - r.m_f) / h if rp.converged else (r.m_f - rm.m_f) / h
            one_sided.add(j)
            continue
        assert rp.converged and rm.converged
        fd[j] = (rp.m_f - rm.m_f) / (2 * h)
    # one-sided differences are first order: 1.4e-3 relative measured on dv0
    assert fd[3] == pytest.approx(g[3], rel=5e-3 if 3 in one_sided else 1e-3)
    assert fd[4] == 0.0 and fd[5] == 0.0
    assert fd[1] == pytest.approx(g[1], rel=1e-2, abs=1e-6)


# ------------------------------------------------------------------------ the NLP moves it

@pytest.fixture(scope="module")
def optimised(lifted):
    """A short NLP from a 1 m/s kick along the side the gradient disfavours (tracked there;
    2 m/s does not track from the stored 910.39 kg point): it must move the kick back toward
    the better side."""
    rec, base, pk, chi, r = lifted
    ev = ChiEvaluator(pk, leg=pk.leg_solver())
    g = ev.costate_gradient(chi, r)
    worse = np.r_[chi[:3], 1e-3, 0.0 if g[3] < 0 else math.pi, 0.0]
    p0 = ev.add(chi, r)
    rw = ev.track(worse, p0)
    assert rw.converged
    o = optimise_tr(ev, ev.add(worse, rw), radius=0.005, rounds=2, maxiter=6)
    return pk, o, store.build_record(pk, o.chi, o.res), rw, worse


def test_short_nlp_with_the_kick_in_chi_gains_on_its_start(optimised):
    pk, o, out, rw, worse = optimised
    assert o.res.converged and o.res.m_f > rw.m_f and o.res.m_f * 1000.0 > STORED_M_F
    assert o.chi[3] != worse[3] or o.chi[4] != worse[4]     # it moved the kick
    assert np.all(o.chi >= pk.lower()) and np.all(o.chi <= pk.upper())


def test_its_record_passes_the_checks(optimised):
    pk, o, out, rw, worse = optimised
    dep = out["departure"]
    assert dep["dv0_km_s"] == float(o.chi[3]) and dep["kick_in_chi"]
    assert dep["dv0_direction"]["alpha0"] == float(o.chi[4])
    assert out["spiral"]["state0"] == dep["state"] != dep["gto_perigee_state"]
    assert dep["state"] == list(map(float, spiral.gto_start_state(
        pk.rp_lu, pk.ra_lu, pk.omega_value, C.mu, o.chi[3] * KM_S, o.chi[4], o.chi[5])))
    assert out["chi"]["dv0_km_s"] == float(o.chi[3])
    assert out["problem"]["dv0_in_chi"] is True
    assert check_record(out) == []
    check_stored(out)
    # the checker sees a wrong kick magnitude (1 m/s more: the NLP may have taken the kick
    # to its 0 bound, where a relative change is none)
    bad = dict(out, departure=dict(dep, dv0_km_s=dep["dv0_km_s"] + 1e-3))
    assert check_record(bad)


# ---------------------------------------------------------------------------- definitions

def _def(**top):
    d = to_definition(GtoToHaloProblem(name="user-gto-chi-kick", dv0_bounds_km_s=(0.0, 0.1),
                                       dv0_in_chi=True))
    d.update(top)
    return d


def test_definition_round_trip_and_override():
    d = _def()
    assert d["dv0_in_chi"] is True and d["dv0_bounds_km_s"] == [0.0, 0.1]
    p = from_definition(d)
    assert p.chi_kick and len(p.chi_names) == 6 and to_definition(p) == d
    from orbit_opt import catalogue
    base = catalogue.builtin("paper001-gto-l1halo")
    on = base.with_overrides(["definition.dv0_bounds_km_s=0,0.1", "definition.dv0_in_chi=true"])
    assert on.transfer.chi_kick and on.to_dict()["definition"]["dv0_in_chi"] is True
    assert on.transfer.chi_names[-1] == "omega"             # the catalogue's omega in chi
    off = base.with_overrides(["definition.dv0_bounds_km_s=0,0.1",
                               "definition.omega_in_chi=false"])
    assert not off.transfer.chi_kick and "dv0_in_chi" not in off.to_dict()["definition"]


@pytest.mark.parametrize("edits, expect", [
    (dict(dv0_in_chi="yes"), "dv0_in_chi"),
    (dict(dv0_in_chi=1), "dv0_in_chi"),
    (dict(dv0_bounds_km_s=[0.0, 0.0]), "dv0_in_chi"),        # the kick is off
])
def test_bad_fields_are_named(edits, expect):
    with pytest.raises(ValueError) as e:
        from_definition(_def(**edits))
    assert str(e.value).startswith(expect), str(e.value)


def test_a_given_kick_and_the_kick_in_chi_conflict():
    d = _def()
    d["departure"]["dv0_kick"] = [0.05, 0.0, 0.0]
    with pytest.raises(ValueError) as e:
        from_definition(d)
    assert str(e.value).startswith("departure.dv0_kick"), str(e.value)
    with pytest.raises(ValueError, match="dv0_in_chi"):
        GtoToHaloProblem(dv0_in_chi="true", dv0_bounds_km_s=(0.0, 0.1))
    with pytest.raises(ValueError, match="dv0_in_chi: needs the kick"):
        GtoToHaloProblem(dv0_in_chi=True)
    from orbit_opt import catalogue
    from orbit_opt.errors import ProblemError
    with pytest.raises(ProblemError, match="definition.dv0_in_chi"):
        catalogue.builtin("paper001-gto-l1halo").with_overrides(["definition.dv0_in_chi=true"])
