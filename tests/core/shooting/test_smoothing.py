"""The shooting machinery every dynamics shares (orbit_opt/shooting): Newton solves, the fuel
start and the smoothing continuation, on toy residuals with known answers, plus one check
that the two-body and the CR3BP shooters both go through it."""
import math

import numpy as np
import pytest

from orbit_opt.shooting import newton, smoothing


def _circle_line(z):
    """x^2 + y^2 = 4, x = y: roots (+-sqrt 2, +-sqrt 2)."""
    x, y = z
    return np.array([x * x + y * y - 4.0, x - y]), True


def test_fd_jacobian_forward_and_central():
    z = np.array([1.3, -0.7])
    J_exact = np.array([[2 * z[0], 2 * z[1]], [1.0, -1.0]])
    Jf, F0 = newton.fd_jacobian(_circle_line, z, step=1e-7)
    Jc, _ = newton.fd_jacobian(_circle_line, z, step=1e-7, central=True)
    assert np.allclose(F0, _circle_line(z)[0])
    assert np.allclose(Jf, J_exact, atol=1e-6)
    assert np.allclose(Jc, J_exact, atol=1e-8)


def test_hybrid_asks_the_jacobian_less_often_than_the_residual():
    calls = {"F": 0, "J": 0}

    def residual(z):
        calls["F"] += 1
        return _circle_line(z)

    def jacobian(z, F0):
        calls["J"] += 1
        return newton.fd_jacobian(_circle_line, z, F0)[0]

    z = newton.hybrid(residual, [3.0, 1.0], jacobian, max_nfev=100)
    assert np.allclose(z, [math.sqrt(2), math.sqrt(2)], atol=1e-12)
    assert 1 <= calls["J"] < calls["F"]


def test_hybrid_returns_the_start_when_minpack_raises():
    def bad(z):
        raise FloatingPointError("overflow")
    assert np.array_equal(newton.hybrid(bad, [1.0, 2.0]), [1.0, 2.0])


def test_damped_newton_converges_and_stops_on_failed_propagations():
    jac = lambda z, F: newton.fd_jacobian(_circle_line, z, F)[0]     # noqa: E731
    z, F, ok = newton.damped(_circle_line, jac, [-3.0, -1.0])
    assert ok and np.linalg.norm(F) < 1e-12
    assert np.allclose(z, [-math.sqrt(2), -math.sqrt(2)])

    def failing(z):          # every trial step "fails to propagate": no step is accepted
        F, _ = _circle_line(z)
        return F, bool(np.allclose(z, [3.0, 1.0]))
    z, F, ok = newton.damped(failing, jac, [3.0, 1.0])
    assert np.array_equal(z, [3.0, 1.0])


def test_fuel_starts_use_k0_and_rank_by_residual():
    seen = []

    def make(k, lm0):
        seen.append((k, lm0))
        return np.array([k, lm0])
    c, T = 30.0, 0.2
    # the residual is smallest at k = k0(0.5) * 2
    target = (1 - 0.5) / (c * T) * 2.0
    starts = smoothing.fuel_starts(make, lambda z: abs(z[0] - target) + (z[1] != 0.5),
                                   (0.5, 0.2), (1.0, 0.5, 2.0), c, T)
    assert len(starts) == 6 and len(seen) == 6
    assert starts[0][0] == pytest.approx(0.0, abs=1e-15)
    assert starts[0][1][1] == 0.5 and starts[0][1][0] == pytest.approx(target)
    assert [s[0] for s in starts] == sorted(s[0] for s in starts)


def test_doubling_schedule():
    assert smoothing.doubling(1.0, 1024.0) == [2.0 ** k for k in range(1, 11)]
    assert smoothing.doubling(3.0, 20.0) == [6.0, 12.0, 20.0]
    assert smoothing.doubling(8.0, 8.0) == []


def test_continuation_refines_a_failed_step_and_stops_at_the_floor():
    """A toy family that exists only for p <= 40: doubling from 2 reaches 32, refines towards
    64 down to the ratio floor, and returns the highest p that converged (<= 40)."""
    tried = []

    def step(z, p):
        tried.append(p)
        return p <= 40.0, z + 1, p

    seen = []
    z, p = smoothing.continue_smoothing(step, 0, 2.0, [4.0, 8.0, 16.0, 32.0, 64.0, 128.0],
                                        1.05, lambda p, info: seen.append(p))
    assert 32.0 < p <= 40.0 and p / 40.0 > 1 / 1.05 ** 2
    assert 128.0 not in tried           # stalled below 64: the later targets are not tried
    assert seen == sorted(seen) and z == len(seen)
    # after a refined success the walk goes back to the target (64), not on from the midpoint
    refined = [q for q in seen if q > 32.0]
    assert refined
    for q in refined:
        assert tried[tried.index(q) + 1] == 64.0


def test_continuation_from_no_solution_ends_on_the_first_failure():
    z, p = smoothing.continue_smoothing(lambda z, p: (False, z, None), "z0", None,
                                        [2.0, 4.0], 1.05)
    assert (z, p) == ("z0", None)


def test_continuation_done_ends_the_walk_at_a_reached_target():
    """done(z, p) is asked at each reached target only (not at refined midpoints), with that
    target's z; True ends the walk there, so later targets are never stepped to."""
    tried, asked = [], []

    def step(z, p):         # the first try of 16 fails, so the walk refines once below it
        tried.append(p)
        if p == 16.0 and tried.count(16.0) == 1:
            return False, z, p
        return True, z + 1, p

    def done(z, p):
        asked.append((z, p))
        return p >= 32.0

    z, p = smoothing.continue_smoothing(step, 0, 2.0, [4.0, 8.0, 16.0, 32.0, 64.0], 1.05,
                                        done=done)
    assert p == 32.0 and max(tried) == 32.0
    assert any(8.0 < q < 16.0 for q in tried)          # the refined midpoint was stepped to
    assert [q for _, q in asked] == [4.0, 8.0, 16.0, 32.0]
    assert asked[-1][0] == z == 5
    # without done the same walk goes on to the last target
    tried.clear()
    z2, p2 = smoothing.continue_smoothing(step, 0, 2.0, [4.0, 8.0, 16.0, 32.0, 64.0], 1.05)
    assert p2 == 64.0 and z2 > z


def test_every_dynamics_uses_the_shared_loop(monkeypatch):
    """The two-body leg route and the CR3BP leg both walk p through continue_smoothing (a
    spy counts the calls): one continuation loop, several dynamics."""
    from orbit_opt.cr3bp.leg import LegSolver, CR3BPRouteOptions
    from orbit_opt.cr3bp.problem import HaloToHaloProblem
    from orbit_opt.interplanetary import leg_route as route
    from orbit_opt.interplanetary import earth_mars

    calls = []
    real = smoothing.continue_smoothing

    def spy(*a, **kw):
        calls.append(a[3])
        return real(*a, **kw)
    monkeypatch.setattr(smoothing, "continue_smoothing", spy)

    s = route.solve_leg(earth_mars().leg_problem(4260.62, 4735.1 - 4260.62))
    assert s.converged and s.law == "bang_bang" and len(calls) == 1
    assert calls[0][-1] == 1024.0

    pb = HaloToHaloProblem()
    chi = np.array([pb.constants.days_to_tu(13.48), 0.3451, 1.4874])
    x0, xf, tof = pb.boundary(chi)
    r = LegSolver(pb.spacecraft, pb.constants).solve(x0, xf, tof, CR3BPRouteOptions(), pb.act_origin)
    assert r.converged and r.law == "bang_bang" and len(calls) == 2
    assert calls[1] == smoothing.doubling(1.0, CR3BPRouteOptions().p_max)
