"""The trust-box NLP's round control (cr3bp/nlp.optimise_tr): it re-centres while a round ends
on the box edge, and also after a round that ran out of SLSQP iterations inside the box
having gained at least limit_gain. Each round (nlp.optimise) is replaced by a scripted
stub, so the control itself is what is tested.

The case behind it: circular seed 7's first round hit SLSQP's iteration limit at 1469.29 kg,
inside the box; the NLP then stopped there, while re-centring reaches 1483.25 kg
(docs/research-log/cr3bp-halo.md#fuel-start-along-tof-routes-before-restarts-and-the-nlps-iteration-limit-2026-12-15-third-session)."""
from types import SimpleNamespace

import numpy as np
import pytest

from orbit_opt.cr3bp import nlp

RADIUS, MAXITER = 0.005, 15


class FakeEv:
    periodic = np.zeros(2, bool)

    @staticmethod
    def _scaled(chi):
        return np.asarray(chi, float)


def _run(monkeypatch, script, **kw):
    """script: (move in scaled chi, gain, nit, success) per round."""
    calls = []

    def fake(ev, cur, maxiter, ftol, max_step, halvings, **stall):
        move, gain, nit, ok = script[len(calls)]
        calls.append(cur.m_f)
        chi = cur.chi + np.array([move, 0.0])
        res = SimpleNamespace(m_f=cur.m_f + gain, converged=True)
        return nlp.NlpResult(chi, res, np.zeros(2), nit, nit + 2, ok,
                             "" if ok else "Iteration limit reached", 0.0, [])

    monkeypatch.setattr(nlp, "optimise", fake)
    start = nlp.Point(np.array([0.5, 0.5]), SimpleNamespace(m_f=0.9, converged=True))
    o = nlp.optimise_tr(FakeEv(), start, radius=RADIUS, rounds=10, maxiter=MAXITER, **kw)
    return calls, o


def test_a_round_out_of_iterations_that_gained_is_continued(monkeypatch):
    script = [(0.003, 1e-3, MAXITER, False),     # inside the box, out of iterations, gained
              (RADIUS, 1e-4, 6, True),           # on the edge: re-centred as always
              (0.001, 1e-6, 5, True)]            # converged inside: the end
    calls, o = _run(monkeypatch, script)
    assert len(calls) == 3
    assert o.res.m_f == pytest.approx(0.9 + 1e-3 + 1e-4 + 1e-6)
    assert o.nfev == sum(s[2] + 2 for s in script)


def test_it_stops_when_that_round_gained_little_or_the_rule_is_off(monkeypatch):
    calls, _ = _run(monkeypatch, [(0.003, 1e-6, MAXITER, False), (RADIUS, 1e-4, 6, True)])
    assert len(calls) == 1                                   # 1e-6 < limit_gain 1e-4
    calls, _ = _run(monkeypatch, [(0.003, 1e-3, MAXITER, False), (RADIUS, 1e-4, 6, True)],
                    limit_gain=None)
    assert len(calls) == 1                                   # the former control
    calls, _ = _run(monkeypatch, [(0.003, 1e-3, 9, True), (RADIUS, 1e-4, 6, True)])
    assert len(calls) == 1                                   # converged inside the box
