"""Issue 3: minimum-time extremals (paper 000's single-arc transfers) and the min-fuel family
that leaves them.

Physics checked here, not solver output: on an all-thrust arc the mass falls linearly at the
rate T/c, and H is constant and equal to -lambda0; along the min-fuel family the fold and the
H = 0 end are properties of the extremals, reached only if every point is one.
"""
import numpy as np
import pytest

from orbit_opt import catalogue, solutions
from orbit_opt.equinoctial import min_time as mintime
from orbit_opt.equinoctial.families import with_thrust
from orbit_opt.equinoctial.cost import TransferEvaluator

P = with_thrust(catalogue.builtin("paper000-reference"), 1000.0)


@pytest.fixture(scope="module")
def found():
    sh = mintime.MinTimeShooting(P)
    return sh, mintime.multistart(sh, (3000.0, 11500.0), n_solve=20, seed=1)


def test_multistart_finds_the_papers_transfer_4(found):
    sh, pts = found
    assert len(pts) >= 2
    for q in pts:
        assert q.residual_norm <= 1e-12 and q.lambda0 > 0
    # paper 000 table 5, transfer 4: one continuous powered arc, t_f 10651 s
    t4 = min(pts, key=lambda q: abs(q.tf_s - 10651.0))
    assert t4.tf_s == pytest.approx(10651.0, abs=1.0)
    # and a shorter one exists
    assert pts[0].tf_s < t4.tf_s - 5.0


def test_all_thrust_arc_physics(found):
    sh, pts = found
    sc = P.spacecraft
    for q in pts:
        # mass falls at T/c for the whole arc
        burned = sc.max_thrust_n * q.tf_s / (sc.exhaust_velocity_m_s * sc.initial_mass_kg)
        assert q.x7f == pytest.approx(1.0 - burned, abs=1e-9)
        # H (with lambda7(t_f) = 0) is -lambda0 everywhere on the arc
        lam, x6, tf = sh.split(q.z)
        grid = np.linspace(0.0, tf, 50)
        ys = sh.propagate(q.z, grid).copy()
        ys[:, 13] -= sh.propagate(q.z)[13]
        H = sh._diag(ys.T.copy(), pars=np.repeat(
            np.array([[P.u_max], [P.c], [1.0]]), len(grid), axis=1))[0]
        assert np.max(np.abs(H + q.lambda0)) <= 1e-10


def test_min_time_arc_is_not_a_min_fuel_extremal(found):
    # with H_f = 0 pinning lambda7, S dips below 0 on the arc: Pontryagin's switching law
    # would coast there, so the one-arc transfer is no min-fuel extremal (paper: H_f o(1e-4))
    _, pts = found
    for q in pts:
        assert q.s_fuel_min < -0.1 and not q.is_min_fuel_extremal


def test_fixed_departure_thrust_continuation(found):
    sh, pts = found
    z = sh.fixed_departure_z(pts[1].z)
    out, why = mintime.continue_min_time(P, z, 950.0, x6_0=pts[1].x6_0)
    assert why == "reached the end"
    tfs = [q.tf_s for _, q in out]
    assert np.all(np.diff(tfs) > 0)                  # less thrust, longer transfer
    assert all(q.residual_norm <= 1e-10 for _, q in out)
    assert out[-1][0] == pytest.approx(950.0)


def test_target_path_ends_and_edelbaum_shape():
    p = catalogue.builtin("paper000-10N")
    ev = TransferEvaluator(p)
    np.testing.assert_allclose(mintime.target_path(p, 0.0)[:5], ev.x0_mee[:5], atol=1e-12)
    np.testing.assert_allclose(mintime.target_path(p, 1.0)[:5], ev.target_mee[:5], atol=1e-12)
    # a 64 deg plane change: Edelbaum's path climbs above both orbits, turning the plane late
    p_s = [mintime.target_path(p, s)[0] for s in np.linspace(0, 1, 21)]
    assert max(p_s) > 1.5 * ev.target_mee[0]
    with pytest.raises(ValueError):
        mintime.target_path(p, 0.5, "spiral")


def test_min_fuel_family_from_min_time_reaches_the_stored_extremal(found):
    """The family leaving the shortest min-time transfer passes a fold (a coast born at
    ~310 s), two more turning points, and ends at H = 0 on the stored global extremal."""
    _, pts = found
    p = P.with_overrides(["bounds.tf_s=[10000.0, 40000.0]"])
    fam, why = mintime.min_fuel_family(p, pts[0], max_points=1000)
    assert why.startswith("H -> 0"), why
    tfs = np.array([tf for tf, _ in fam])
    turns = [tfs[i] for i in range(1, len(tfs) - 1)
             if (tfs[i] - tfs[i - 1]) * (tfs[i + 1] - tfs[i]) < 0]
    assert len(turns) >= 2 and min(abs(t - 24510.0) for t in turns) < 100.0
    assert all(q.residual_norm <= 1e-10 and q.violation is None for _, q in fam)
    hs = [q.evaluation.h_f for _, q in fam[3:]]
    assert max(hs) < 0                                # below a free-time extremal, H < 0
    tf_end, q_end = fam[-1]
    assert abs(q_end.evaluation.h_f) < 1e-4
    pg = catalogue.builtin("paper000-global")
    ft = mintime.free_time_from(pg, tf_end, q_end.u)
    rec = solutions.stored("paper000-global")
    assert ft.residual_norm <= 1e-12 and ft.violation is None
    assert ft.evaluation.j_mod <= 1e-9
    assert ft.evaluation.x7f == pytest.approx(rec["x7f"], abs=1e-8)
    assert ft.chi[7] == pytest.approx(rec["tf_s"], abs=1e-3)
