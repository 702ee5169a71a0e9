"""The CR3BP walk from p = 1 to bang-bang (LegSolver.continuation / to_bang_bang): it stops at
the first p = 2^k >= 8 from which the bang-bang problem converges, and its jump guard keeps
it on its family.

The candidate (tests/data/cr3bp_l1l2_jump_candidate.json) is a DE candidate of L1 -> L2 whose
smoothed family has a second extremal close by: with longer steps Newton lands on it between
p = 27.5 and 30.8 (997.03 -> 993.79 kg), and bang-bang then gives 993.80 kg instead of
997.04 kg (measured 2026-12-15)."""
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from orbit_opt import catalogue
from orbit_opt.cr3bp.leg import RouteOptions
from orbit_opt.shooting import smoothing
from orbit_opt.strategies import cr3bp_work

CAND = json.loads((Path(__file__).parent / "data" / "cr3bp_l1l2_jump_candidate.json").read_text())


def test_jumped_compares_the_rate_per_unit_log_p():
    hist = [(0.0, 0.99), (0.1, 0.9901)]               # 1e-3 per unit ln p
    assert not smoothing.jumped(hist, 0.2, 0.9902, 20.0)
    assert not smoothing.jumped(hist, 0.3, 0.9904, 20.0)     # 1.5e-3: the same rate, longer step
    assert smoothing.jumped(hist, 0.2, 0.9872, 20.0)         # -0.0029 in 0.1: 29x the rate
    assert not smoothing.jumped(hist[:1], 0.2, 0.5, 20.0)    # no rate to compare yet
    assert not smoothing.jumped([], 0.2, 0.5, 20.0)


@pytest.fixture(scope="module")
def start():
    problem = catalogue.builtin(CAND["problem"])
    tp, leg = cr3bp_work._SOLVERS.get(problem)
    x0, xf, tof = tp.boundary(np.array(CAND["chi"]))
    z1 = leg.fuel_from_energy(x0, xf, tof, np.array(CAND["z_energy"]), RouteOptions())
    assert z1 is not None
    return leg, (x0, xf, tof), z1, tp.spacecraft.m0_kg


def _walk(start, **opts):
    leg, (x0, xf, tof), z1, m0 = start
    stages = []
    bb, z, p = leg.to_bang_bang(x0, xf, tof, z1, 1.0, replace(RouteOptions(), **opts), stages)
    assert bb.converged
    return bb.m_f * m0, p, stages


def test_the_walk_stops_at_the_first_p_whose_bang_bang_converges(start):
    m_f, p, stages = _walk(start)
    assert m_f == pytest.approx(997.0428, abs=1e-3)
    assert p < RouteOptions().p_max and math.log2(p) == int(math.log2(p)) and p >= 8
    tries = [s for s in stages if s[0] == "bang_bang_try"]
    # every power of 2 from 8 below p was tried and failed, and nothing was walked above p
    assert [s[1] for s in tries] == [2.0 ** k for k in range(3, int(math.log2(p)))]
    assert max(s[1] for s in stages if s[0] == "smooth") == p
    assert stages[-1][0] == "bang_bang" and stages[-1][2]
    # the walk to the end of the schedule gives the same bang-bang root
    m_end, p_end, _ = _walk(start, bang_bang_from=math.inf)
    assert p_end > p and m_end == pytest.approx(m_f, abs=1e-8)


def test_the_jump_guard_keeps_the_walk_on_its_family(start):
    m_f, _, stages = _walk(start, regrow=1.5)
    assert m_f == pytest.approx(997.0428, abs=1e-3)
    smooth = [s[3] for s in stages if s[0] == "smooth"]
    assert max(abs(np.diff(smooth))) < 1e-3             # no 3 kg step on the way (internal units)
    # without the guard the same step control lands on the other extremal
    m_jump, _, _ = _walk(start, regrow=1.5, max_jump=math.inf)
    assert m_jump < m_f - 3.0
