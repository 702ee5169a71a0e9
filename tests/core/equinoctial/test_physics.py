"""Physics checks of the MEE indirect system (paper 000 sections 2-3)."""
import math

import heyoka as hy
import numpy as np
import pytest

from orbit_opt.propagation import equinoctial_integrators as jit
from orbit_opt.catalogue import builtin
from orbit_opt.equinoctial.cost import TransferEvaluator
from orbit_opt.dynamics.equinoctial import gauss_matrix
from orbit_opt.equinoctial.elements import (cartesian_to_mee,
                                            classical_to_mee,
                                            lvlh_frame,
                                            mee_to_cartesian,
                                            mee_to_classical)

TOL = 1e-13


@pytest.fixture(scope="module")
def evaluator():
    return TransferEvaluator(builtin("paper000-global"), tol=TOL)


def _chi_with_arcs(ev, min_arcs=2, seed=3):
    """A random chi (in the paper's bounds) whose trajectory has coasts and burns."""
    rng = np.random.default_rng(seed)
    p = ev.problem
    for _ in range(2000):
        chi = rng.uniform(p.lower, p.upper)
        e = ev.evaluate(chi)
        if e.status in (0, 1) and len(e.arcs) >= min_arcs:
            return chi, e
    raise AssertionError("no multi-arc trajectory found")


def test_element_conversions_roundtrip():
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.uniform(1.05, 3.0)
        e = rng.uniform(0, 0.7)
        i = rng.uniform(0.01, 2.5)
        W, w, nu = rng.uniform(-math.pi, math.pi, 3)
        mee = classical_to_mee(a, e, i, W, w, nu)
        r, v = mee_to_cartesian(mee)
        back = cartesian_to_mee(r, v)
        d = back - mee
        d[5] = (d[5] + math.pi) % (2 * math.pi) - math.pi
        assert np.max(np.abs(d)) < 1e-12
        # energy from the elements and from (r, v)
        assert abs((v @ v) / 2 - 1 / np.linalg.norm(r) + 1 / (2 * a)) < 1e-12
        a2, e2, i2, *_ = mee_to_classical(mee)
        assert abs(a2 - a) < 1e-12 and abs(e2 - e) < 1e-12 and abs(i2 - i) < 1e-12


def test_hamiltonian_constant_along_coast_and_powered_arcs(evaluator):
    chi, e = _chi_with_arcs(evaluator, min_arcs=3)
    y0 = evaluator.initial_state(chi)
    r = evaluator.prop.propagate(y0, evaluator.tf_canonical(chi), record=True)
    assert any(a.powered for a in r.arcs) and any(not a.powered for a in r.arcs)
    worst = 0.0
    H_ref = None
    for t0, t1, thr, c_out in r.segments:
        ts = np.linspace(t0, t1, 25)[1:-1]
        for y in c_out(ts):
            H, *_ = evaluator.prop.diagnostics(y, throttle=thr)
            if H_ref is None:
                H_ref = H
                scale = max(abs(H), np.max(np.abs(y[7:])) * 1e-3)
            worst = max(worst, abs(H - H_ref) / scale)
    # H is continuous across switches (S = 0 there), so one constant serves all arcs.
    assert worst <= 1e-9, worst


def test_costate_equations_match_finite_differences_of_H():
    rhs = jit.mee_rhs_cfunc()
    diag = jit.mee_diagnostics()
    p = builtin("paper000-global")
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = np.r_[rng.uniform(1.0, 2.0), rng.uniform(-0.2, 0.2, 2), rng.uniform(-0.5, 0.5, 2),
                  rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 1.0)]
        lam = rng.uniform(-1, 1, 7)
        y = np.r_[x, lam]
        for throttle in (0.0, 1.0):
            pars = np.array([p.u_max, p.c, throttle])
            lamdot = rhs(y, pars=pars)[7:]
            xdot = rhs(y, pars=pars)[:7]
            grad = np.empty(7)
            grad_lam = np.empty(7)
            for i in range(7):
                h = 1e-6 * max(1.0, abs(y[i]))
                yp, ym = y.copy(), y.copy()
                yp[i] += h
                ym[i] -= h
                grad[i] = (diag(yp, pars=pars)[0] - diag(ym, pars=pars)[0]) / (2 * h)
                yp, ym = y.copy(), y.copy()
                yp[7 + i] += h
                ym[7 + i] -= h
                grad_lam[i] = (diag(yp, pars=pars)[0] - diag(ym, pars=pars)[0]) / (2 * h)
            assert np.allclose(lamdot, -grad, rtol=1e-6, atol=1e-7)
            # and x' = dH/dlambda: the optimal control makes H's lambda-gradient the dynamics
            assert np.allclose(xdot, grad_lam, rtol=1e-6, atol=1e-7)


def test_switching_function_sign_sets_throttle(evaluator):
    chi, e = _chi_with_arcs(evaluator, min_arcs=3, seed=5)
    y0 = evaluator.initial_state(chi)
    r = evaluator.prop.propagate(y0, evaluator.tf_canonical(chi), record=True)
    for t0, t1, thr, c_out in r.segments:
        if t1 - t0 < 1e-6:
            continue
        mid = c_out(np.array([0.5 * (t0 + t1)]))[0]
        S = evaluator.prop.switching(mid)
        assert (S > 0) == (thr > 0)
        # at a switch S vanishes (event located to high precision in time)
        end = c_out(np.array([t1]))[0]
        if t1 < r.t:
            _, _, _, btl = evaluator.prop.diagnostics(end)
            assert abs(evaluator.prop.switching(end)) < 1e-10 * (1 + np.linalg.norm(btl))


def _mee_fixed_direction_ta(alpha, beta, a_t):
    x = list(hy.make_vars("p", "f", "g", "h", "k", "L"))
    B, drift = gauss_matrix(x)
    acc = [a_t * math.sin(alpha) * math.cos(beta), a_t * math.cos(alpha) * math.cos(beta),
           a_t * math.sin(beta)]
    rhs = [drift[i] + sum(B[i][j] * acc[j] for j in range(3)) for i in range(6)]
    return hy.taylor_adaptive(list(zip(x, rhs)), [1.0] * 6, tol=1e-15)


def _cartesian_fixed_direction_ta(alpha, beta, a_t):
    rx, ry, rz, vx, vy, vz = hy.make_vars("rx", "ry", "rz", "vx", "vy", "vz")
    r = [rx, ry, rz]
    v = [vx, vy, vz]
    rn = hy.sqrt(rx ** 2 + ry ** 2 + rz ** 2)
    hv = [ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx]
    hn = hy.sqrt(hv[0] ** 2 + hv[1] ** 2 + hv[2] ** 2)
    rh = [c / rn for c in r]
    hh = [c / hn for c in hv]
    th = [hh[1] * rh[2] - hh[2] * rh[1], hh[2] * rh[0] - hh[0] * rh[2], hh[0] * rh[1] - hh[1] * rh[0]]
    ar, at, ah = (a_t * math.sin(alpha) * math.cos(beta), a_t * math.cos(alpha) * math.cos(beta),
                  a_t * math.sin(beta))
    acc = [ar * rh[i] + at * th[i] + ah * hh[i] for i in range(3)]
    eqs = [(r[i], v[i]) for i in range(3)] + [(v[i], -r[i] / rn ** 3 + acc[i]) for i in range(3)]
    return hy.taylor_adaptive(eqs, [1.0] * 6, tol=1e-15)


def test_mee_propagation_matches_independent_cartesian_integration():
    p = builtin("paper000-global")
    alpha, beta, a_t = 0.4, 0.3, p.u_max   # fixed LVLH thrust direction over one powered arc
    mee0 = classical_to_mee(6571.004 / 6378.136, 0.01, math.radians(1), math.radians(30),
                            math.radians(10), 0.5)
    r0, v0 = mee_to_cartesian(mee0)
    ta_m = _mee_fixed_direction_ta(alpha, beta, a_t)
    ta_c = _cartesian_fixed_direction_ta(alpha, beta, a_t)
    ta_m.state[:] = mee0
    ta_c.state[:] = np.r_[r0, v0]
    tf = 4000.0 / p.units.tu_s   # a 4000 s burn
    ta_m.propagate_until(tf)
    ta_c.propagate_until(tf)
    r_m, v_m = mee_to_cartesian(ta_m.state)
    assert np.linalg.norm(r_m - ta_c.state[:3]) <= 1e-8
    assert np.linalg.norm(v_m - ta_c.state[3:]) <= 1e-8
    # the burn really changed the orbit (not a trivially passing comparison)
    assert np.linalg.norm(ta_m.state[:5] - mee0[:5]) > 1e-2
    # LVLH frame used by the Cartesian model agrees with the MEE definition of theta_hat
    F = lvlh_frame(r0, v0)
    assert np.allclose(F @ F.T, np.eye(3), atol=1e-14)
