"""The optional initial impulse Delta v0 of a circular departure (paper 001 section 5.4.1):
chi += (dv0_km_s [km/s], alpha0, delta0 [rad]), off by default."""
import math

import numpy as np
import pytest

from orbit_opt.cr3bp import EARTH_MOON, store
from orbit_opt.verify.cr3bp import check_record
from orbit_opt.cr3bp.leg import CR3BPRouteOptions
from orbit_opt.cr3bp.nlp import ChiEvaluator, Point
from orbit_opt.cr3bp.problem import CircularToHaloProblem, circular_state, kick_direction
from orbit_opt.cr3bp.definition import from_definition, to_definition

from cr3bp_reference import check_stored, stored

MU = EARTH_MOON.mu
KM_S = EARTH_MOON.time_s / EARTH_MOON.length_km       # 1 km/s in L/TU
OFF = CircularToHaloProblem()
ON = CircularToHaloProblem(dv0_bounds_km_s=(0.0, 0.2))
CHI = np.array([40.0 / EARTH_MOON.time_s * 86400.0, 1.0, 0.3, 2.0, 1.1])   # TOF 40 d


def test_kick_off_leaves_chi_and_boundary_as_before():
    assert OFF.chi_names == ("tof", "Omega", "i", "theta", "tau_h") and not OFF.kick
    c = EARTH_MOON
    assert np.array_equal(OFF.lower(), [c.days_to_tu(30.0), 0.0, -math.pi / 2, 0.0, 0.0])
    assert np.array_equal(OFF.upper(), [c.days_to_tu(50.0), 2 * math.pi, math.pi / 2,
                                        2 * math.pi, OFF.halo2.T_h])
    x0, xf, tof = OFF.boundary(CHI)
    assert np.array_equal(x0, circular_state(OFF.r0_lu, *CHI[1:4], MU)) and tof == CHI[0]
    assert "dv0_bounds_km_s" not in to_definition(OFF) and "dv0_bounds_km_s" not in OFF.spec()
    assert "dv0_km_s" not in OFF.departure_record(CHI)
    assert OFF.boundary_jacobian(CHI)[0].shape == (6, 5)


def test_kick_on_adds_exactly_the_impulse_to_the_velocity():
    assert ON.chi_names[5:] == ("dv0_km_s", "alpha0", "delta0") and len(ON.lower()) == 8
    assert np.array_equal(ON.lower()[5:], [0.0, -math.pi, -math.pi / 2])
    assert np.array_equal(ON.upper()[5:], [0.2, math.pi, math.pi / 2])
    chi = np.r_[CHI, 0.15, 0.4, -0.3]
    x0, xf, tof = ON.boundary(chi)
    x_off = OFF.boundary(CHI)[0]
    assert np.array_equal(x0[:3], x_off[:3])
    dv = x0[3:6] - x_off[3:6]
    assert np.linalg.norm(dv) / KM_S == pytest.approx(0.15, rel=1e-13)
    assert np.allclose(dv, 0.15 * KM_S * kick_direction(*CHI[1:4], 0.4, -0.3), atol=1e-15)
    # the frame: (0, 0) along the circular velocity, alpha = pi/2 radial, delta = pi/2 normal
    r = x_off[:3] + [MU, 0, 0]
    v = x_off[3:6] + np.array([-r[1], r[0], 0.0])
    u_r, u_t = r / np.linalg.norm(r), v / np.linalg.norm(v)
    assert np.allclose(kick_direction(*CHI[1:4], 0.0, 0.0), u_t, atol=1e-15)
    assert np.allclose(kick_direction(*CHI[1:4], math.pi / 2, 0.0), u_r, atol=1e-15)
    assert np.allclose(kick_direction(*CHI[1:4], 0.0, math.pi / 2), np.cross(u_r, u_t),
                       atol=1e-15)
    # a kick of 0 is the circular state itself
    assert np.array_equal(ON.boundary(np.r_[CHI, 0.0, 0.4, -0.3])[0], x_off)
    rec = ON.departure_record(chi)
    assert rec["state"] == list(x0) and rec["circular_state"] == list(x_off)
    assert rec["dv0_km_s"] == 0.15


def test_kick_jacobian_matches_differences():
    chi = np.r_[CHI, 0.15, 0.4, -0.3]
    d0, df, dt = ON.boundary_jacobian(chi)
    assert d0.shape == df.shape == (6, 8) and np.array_equal(dt, np.eye(8)[0])
    for j in range(8):
        h = 1e-6 * (ON.upper()[j] - ON.lower()[j])
        cp, cm = chi.copy(), chi.copy()
        cp[j] += h
        cm[j] -= h
        (xp, fp, _), (xm, fm, _) = ON.boundary(cp), ON.boundary(cm)
        assert np.allclose(d0[:, j], (xp - xm) / (2 * h), rtol=1e-6, atol=1e-8), j
        assert np.allclose(df[:, j], (fp - fm) / (2 * h), rtol=1e-5, atol=1e-7), j


def _def(**edits):
    d = to_definition(CircularToHaloProblem(name="user-kick", dv0_bounds_km_s=(0.0, 0.2)))
    d.update(edits)
    return d


def test_kick_definition_round_trip():
    d = _def()
    assert d["dv0_bounds_km_s"] == [0.0, 0.2]
    p = from_definition(d)
    assert p.kick and p.dv0_bounds_km_s == (0.0, 0.2) and to_definition(p) == d
    off = from_definition(_def(dv0_bounds_km_s=[0, 0]))
    assert not off.kick and len(off.chi_names) == 5


@pytest.mark.parametrize("value", [[-0.1, 0.2], [0.0, float("nan")], [0.3, 0.1], [0.0, 6.0],
                                   [0.2, 0.2], "fast", [0.1], None, [True, 1.0]])
def test_bad_kick_definitions_are_rejected_naming_the_field(value):
    with pytest.raises(ValueError, match="dv0_bounds_km_s"):
        from_definition(_def(dv0_bounds_km_s=value))
    if isinstance(value, list) and len(value) == 2:
        with pytest.raises(ValueError, match="dv0_bounds_km_s"):
            CircularToHaloProblem(dv0_bounds_km_s=tuple(value))


@pytest.fixture(scope="module")
def stored_start():
    """The stored circular -> L1 halo extremal as a Point of the kick problem at dv0 = 0."""
    sol = stored("circular-l1halo")
    ev = ChiEvaluator(ON, CR3BPRouteOptions())
    chi = np.r_[[sol["chi"][k] for k in OFF.chi_names], 0.0, 0.0, 0.0]
    x0, xf, tof = ON.boundary(chi)
    lam0 = np.array(sol["legs"][0]["lambda0"]) / np.r_[[sol["spacecraft"]["m0_kg"]] * 6, 1.0]
    r = ev.leg.bang_bang(x0, xf, tof, lam0)
    return sol, ev, chi, r


def test_kick_of_zero_reproduces_the_stored_solution(stored_start):
    sol, ev, chi, r = stored_start
    assert r.converged
    assert r.m_f * sol["spacecraft"]["m0_kg"] == pytest.approx(sol["m_f_kg"], abs=1e-6)


def test_kick_costate_gradient_matches_differences_and_record_checks(stored_start):
    """A 20 m/s kick tracked from the stored extremal: the costate gradient (through
    boundary_jacobian) equals central differences of m_f, and the record re-propagates."""
    sol, ev, chi0, r0 = stored_start
    chi = chi0.copy()
    chi[5:] = [0.02, 0.5, 0.2]
    r = ev.track(chi, Point(chi0, r0))
    assert r.converged and r.law == "bang_bang"
    g = ev.costate_gradient(chi, r)
    gf = ev.fd_gradient(chi, r, rel=1e-6)
    assert np.all(np.isfinite(gf))
    assert np.allclose(g, gf, rtol=1e-4, atol=1e-7), (g, gf)
    assert abs(g[5]) > 1e-3          # m_f [m0 per km/s] depends on the kick
    rec = store.build_record(ON, chi, r)
    assert rec["legs"][0]["x0"][:6] == rec["departure"]["state"]
    assert check_record(rec) == []
    check_stored(rec)
    bad = dict(rec, departure=dict(rec["departure"], dv0_km_s=0.03))
    assert any("circular" in w or "impulse" in w for w in check_record(bad))


def test_kick_problem_through_the_pipeline_rows_converges_at_the_energy_level():
    """A user-defined problem with the kick on, as the pipeline carries it (CR3BPProblem,
    multistep.ROUTES["cr3bp"], cr3bp_work.energy_rows): chi of length 8 and an energy
    solution from scratch at a cheap setting (r0 250 000 km, TOF 20 d: ~2 revolutions)."""
    from orbit_opt.cr3bp.request import cr3bp_from_dict
    from orbit_opt.cr3bp import work as cr3bp_work
    from orbit_opt.registry import ROUTES
    d = to_definition(CircularToHaloProblem(name="user-kick", r0_km=250000.0,
                                            tof_days=(5.0, 30.0), dv0_bounds_km_s=(0.0, 0.2)))
    p = cr3bp_from_dict(dict(name="user-kick", definition=d, dynamics="cr3bp",
                             search=dict(tangential_starts=[0.3, 0.5, 0.8], energy_starts=1)))
    rt = ROUTES["cr3bp"]
    lo, hi = rt.bounds(p)
    assert rt.chi_names(p)[5:] == ["dv0_km_s", "alpha0", "delta0"] and len(lo) == len(hi) == 8
    # the energy solution without a kick (from lambda = 0, which converges here) is the warm
    # start of the rows, as a neighbour row's costates are in the pipeline
    tp, leg = cr3bp_work.SOLVERS.get(p)
    chi0 = np.array([EARTH_MOON.days_to_tu(20.0), 0.0, 0.0, 2.0, 0.35, 0.0, 0.0, 0.0])
    z0, _, ok, _ = leg.newton(*tp.boundary(chi0), np.zeros(6), "energy", max_nfev=40)
    assert ok
    warm = np.r_[z0, np.zeros(cr3bp_work.WARM)]
    kicks = ((0.0, 0.0, 0.0), (0.05, 0.0, 0.0), (0.05, math.pi / 2, 0.0))
    rows = np.array([np.r_[chi0[:5], k, warm] for k in kicks])
    out = cr3bp_work.energy_rows(p, rows)
    assert np.array_equal(out[:, 1], [1.0, 1.0, 1.0]), out
    assert out[0, 0] == pytest.approx(leg.energy_mass(tp.boundary(chi0)[0], z0, chi0[0]) * 1500)
    assert np.all((1400.0 < out[:, 0]) & (out[:, 0] < 1500.0))
    assert len(set(out[:, 0])) == 3                # each kick changes the energy optimum


def test_the_kick_can_be_switched_on_by_an_override_and_bad_bounds_are_named():
    """`orbit-opt request paper001-circular-l1halo --set definition.dv0_bounds_km_s=0,0.06`:
    the catalogue definition leaves the key out while the kick is off."""
    from orbit_opt import catalogue
    from orbit_opt.errors import ProblemError
    base = catalogue.builtin("paper001-circular-l1halo")
    on = base.with_overrides(["definition.dv0_bounds_km_s=0,0.06"])
    assert on.transfer.kick and on.transfer.chi_names[-3:] == ("dv0_km_s", "alpha0", "delta0")
    # another override leaves the definition (and its records) as they were
    assert "dv0_bounds_km_s" not in base.with_overrides(["search.seed=3"]).to_dict()["definition"]
    with pytest.raises(ProblemError, match="dv0_bounds_km_s"):
        base.with_overrides(["definition.dv0_bounds_km_s=0,9"])
    with pytest.raises(ProblemError, match="dv0_bounds_km_s"):   # not a circular departure
        catalogue.builtin("paper001-l1halo-l2halo").with_overrides(
            ["definition.dv0_bounds_km_s=0,0.1"])
