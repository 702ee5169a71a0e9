"""Phases of a closed curve (a time on a halo orbit, an angle of the departure orbit) whose
bounds span a whole period: chi and chi + period are the same transfer, so the NLP over chi
may cross such a bound (cr3bp/nlp.py), and the result is stored back inside the box. Found
on L1 -> L2 seed 4: the NLP stopped at tau_h1 = 0, tau_h2 = T_h (989.64 kg); allowed to cross,
it reached 996.84 kg."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from orbit_opt import catalogue
from orbit_opt.cr3bp import nlp
from orbit_opt.cr3bp.problem import CircularToHaloProblem, HaloToHaloProblem


def test_periods_are_the_phases_with_a_whole_period_box():
    full = catalogue.builtin("paper001-l1halo-l2halo").transfer
    per = full.periods()
    T1, T2 = full.upper()[1], full.upper()[2]
    assert np.isnan(per[0]) and per[1] == pytest.approx(T1) and per[2] == pytest.approx(T2)
    narrow = HaloToHaloProblem(tau_h1_bounds=(0.2, 0.5))
    assert np.isnan(narrow.periods()[1]) and np.isfinite(narrow.periods()[2])
    circ = CircularToHaloProblem()
    assert list(np.isfinite(circ.periods())) == [False, True, False, True, True]
    assert circ.periods()[1] == pytest.approx(2 * math.pi)
    gto = catalogue.builtin("paper001-gto-l1halo").transfer
    # tau_s: a spiral; omega (in chi) over [0, 2 pi]
    assert list(np.isfinite(gto.periods())) == [False, False, True, True]


@pytest.mark.parametrize("name", ["paper001-l1halo-l2halo", "paper001-circular-l1halo"])
def test_a_whole_period_later_is_the_same_boundary(name):
    tp = catalogue.builtin(name).transfer
    chi = 0.5 * (tp.lower() + tp.upper())
    shifted = chi + np.nan_to_num(tp.periods())
    for a, b in zip(tp.boundary(chi), tp.boundary(shifted)):
        assert np.allclose(a, b, rtol=0, atol=1e-12)


class _Periodic(nlp.ChiEvaluator):
    """An analytic 'family' on the L1 -> L2 box: m_f = cos(2 pi (tau_h2 - 0.3) / T2) / 2 +
    const, maximal at tau_h2 = 0.3 TU, which from a start at T2 - 0.05 lies across the
    bound T2."""

    def __init__(self, problem):
        super().__init__(problem, leg=SimpleNamespace())
        self.T2 = problem.upper()[2]

    def _m(self, chi):
        return 0.99 + 0.005 * math.cos(2 * math.pi * (chi[2] - 0.3) / self.T2) \
            - 0.01 * (chi[0] - 3.1) ** 2 - 0.01 * (chi[1] - 0.3) ** 2

    def track(self, chi, start=None, max_halvings=6):
        return SimpleNamespace(converged=True, m_f=self._m(chi), z=np.zeros(7))

    def gradient(self, chi, res, start=None):
        h = 1e-7
        return np.array([(self._m(chi + h * e) - self._m(chi - h * e)) / (2 * h)
                         for e in np.eye(3)])


def test_the_nlp_crosses_a_phase_bound_and_wraps_the_result():
    tp = catalogue.builtin("paper001-l1halo-l2halo").transfer
    ev = _Periodic(tp)
    chi0 = np.array([3.1, 0.3, ev.T2 - 0.05])
    start = nlp.Point(chi0, ev.track(chi0))
    o = nlp.optimise_tr(ev, start, radius=0.05, rounds=40, maxiter=20)
    assert o.chi[2] > ev.T2 + 0.25                 # past the bound, at the maximum
    assert o.res.m_f == pytest.approx(0.995, abs=1e-6)
    w = ev.wrap(o.chi)
    assert w[2] == pytest.approx(0.3, abs=1e-3) and w[0] == o.chi[0] and w[1] == o.chi[1]
    # without the period the same NLP stops on the bound
    ev.periodic[:] = False
    o2 = nlp.optimise_tr(ev, start, radius=0.05, rounds=40, maxiter=20)
    assert o2.chi[2] <= ev.T2 + 1e-9 and o2.res.m_f < 0.995 - 5e-4
