"""The CR3BP walk from p = 1 to bang-bang (LegSolver.continuation / to_bang_bang): it stops at
the first p = 2^k >= 8 from which the bang-bang problem converges, and its jump guard keeps
it on its family.

The candidate (tests/support/data/cr3bp_l1l2_jump_candidate.json) is a DE candidate of L1 -> L2 whose
smoothed family has a second extremal close by: with longer steps Newton lands on it between
p = 27.5 and 30.8 (997.03 -> 993.79 kg), and bang-bang then gives 993.80 kg instead of
997.04 kg (measured 2026-12-15).

Whether a given step lands there is decided by the last bits (the compiled integrators target
the host CPU): the regrow = 1.5 walk's step 27.53 -> 30.81 lands on 993.79 kg after a one-ulp
change of chi[0] or chi[1] or at tol 1e-12, and fails (then is refined, on the family) at
the stored chi on an AVX2 host. So the guard is tested on a landing made certain: one Newton
solve of the walk at p = 32 is started from the other extremal's solution stored beside the
candidate. The walks start from the family's stored solution at p = 8, after the first step,
which the guard cannot judge (no rate yet)."""
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from paths import DATA

from orbit_opt import catalogue
from orbit_opt.cr3bp.leg import CR3BPRouteOptions
from orbit_opt.shooting import smoothing
from orbit_opt.cr3bp import work as cr3bp_work

CAND = json.loads((Path(DATA) / "cr3bp_l1l2_jump_candidate.json").read_text())


def test_jumped_compares_the_rate_per_unit_log_p():
    hist = [(0.0, 0.99), (0.1, 0.9901)]               # 1e-3 per unit ln p
    assert not smoothing.jumped(hist, 0.2, 0.9902, 20.0)
    assert not smoothing.jumped(hist, 0.3, 0.9904, 20.0)     # 1.5e-3: the same rate, longer step
    assert smoothing.jumped(hist, 0.2, 0.9872, 20.0)         # -0.0029 in 0.1: 29x the rate
    assert not smoothing.jumped(hist[:1], 0.2, 0.5, 20.0)    # no rate to compare yet
    assert not smoothing.jumped([], 0.2, 0.5, 20.0)
    # a re-solve at the last accepted p, or two accepted steps at one p: no rate, no jump
    # (these divided by zero once, ending a candidate's route)
    assert not smoothing.jumped(hist, 0.1, 0.5, 20.0)
    assert not smoothing.jumped([(0.1, 0.99), (0.1, 0.9901)], 0.2, 0.5, 20.0)


@pytest.fixture(scope="module")
def start():
    problem = catalogue.builtin(CAND["problem"])
    tp, leg = cr3bp_work.SOLVERS.get(problem)
    x0, xf, tof = tp.boundary(np.array(CAND["chi"]))
    z1 = leg.fuel_from_energy(x0, xf, tof, np.array(CAND["z_energy"]), CR3BPRouteOptions())
    assert z1 is not None
    return leg, (x0, xf, tof), z1, tp.spacecraft.m0_kg


def _walk(start, **opts):
    leg, (x0, xf, tof), z1, m0 = start
    stages = []
    bb, z, p = leg.to_bang_bang(x0, xf, tof, z1, 1.0, replace(CR3BPRouteOptions(), **opts), stages)
    assert bb.converged
    return bb.m_f * m0, p, stages


def test_the_walk_stops_at_the_first_p_whose_bang_bang_converges(start):
    m_f, p, stages = _walk(start)
    # which of the candidate's two extremals the walk from p = 1 ends on is decided by its
    # first step (p 1 -> 2, which no guard can judge) and so by the host's last bits: one-ulp
    # changes of z_energy or chi[0] send it to the other one on an AVX2 host
    assert m_f == pytest.approx(997.0428, abs=1e-3) or m_f == pytest.approx(993.80, abs=0.02)
    assert p < CR3BPRouteOptions().p_max and math.log2(p) == int(math.log2(p)) and p >= 8
    tries = [s for s in stages if s[0] == "bang_bang_try"]
    # every power of 2 from 8 below p was tried and failed, and nothing was walked above p
    assert [s[1] for s in tries] == [2.0 ** k for k in range(3, int(math.log2(p)))]
    assert max(s[1] for s in stages if s[0] == "smooth") == p
    assert stages[-1][0] == "bang_bang" and stages[-1][2]
    # the walk to the end of the schedule gives the same bang-bang root
    m_end, p_end, _ = _walk(start, bang_bang_from=math.inf)
    assert p_end > p and m_end == pytest.approx(m_f, abs=1e-8)


ON_FAMILY, OTHER = CAND["on_family"], CAND["other_extremal"]


@pytest.fixture(scope="module")
def leg_at_p8():
    problem = catalogue.builtin(CAND["problem"])
    tp, leg = cr3bp_work.SOLVERS.get(problem)
    return leg, tp.boundary(np.array(CAND["chi"])), tp.spacecraft.m0_kg


def _walk_from_p8(leg_at_p8, monkeypatch=None, **opts):
    """The smoothing walk p = 8 -> 64 from the family's stored solution: (m_f [kg] at its end,
    p reached, smoothed m_f [kg] by p, whether the landing was made). With monkeypatch, the
    first damped Newton solve of a step to p = 32 starts from the other extremal's stored
    solution there instead (a landing on it, whatever the host's last bits).

    min_step_ratio 1.01: a refused step is refined like a failed one, and with the default
    1.05 a refused step shorter than 1.05^2 in p ends the walk (the first try of p = 32 comes
    from p = 29.34 here: 1.09)."""
    leg, (x0, xf, tof), m0 = leg_at_p8
    landed = []
    if monkeypatch is not None:
        newton = leg.newton

        def landing(x0_, xf_, tof_, z, law, p=1.0, max_nfev=60, method="auto"):
            if not landed and law == "fuel_exp" and p == OTHER["p"] and method == "newton":
                landed.append(p)
                z = np.array(OTHER["z"])
            return newton(x0_, xf_, tof_, z, law, p, max_nfev=max_nfev, method=method)

        monkeypatch.setattr(leg, "newton", landing)
    stages = []
    z, p = leg.continuation(x0, xf, tof, np.array(ON_FAMILY["z"]), ON_FAMILY["p"],
                            replace(CR3BPRouteOptions(), p_max=64.0, min_step_ratio=1.01, **opts),
                            stages)
    if monkeypatch is not None:
        monkeypatch.undo()
    m_f = float(leg.propagate(x0, z, tof, "fuel_exp", p).y[6]) * m0
    smooth = {s[1]: s[3] * m0 for s in stages if s[0] == "smooth"}
    return m_f, p, smooth, bool(landed)


def test_the_jump_guard_keeps_the_walk_on_its_family(leg_at_p8, monkeypatch):
    # the stored solutions: each converges where it is stored (no Newton step needed)
    leg, (x0, xf, tof), m0 = leg_at_p8
    for s in (ON_FAMILY, OTHER):
        F, pr = leg.residual(x0, xf, tof, np.array(s["z"]), "fuel_exp", s["p"])
        assert np.linalg.norm(F) < 1e-10 and float(pr.y[6]) * m0 == pytest.approx(
            s["m_f_kg"], abs=1e-3)
    # a landing on the other extremal at p = 32: the guard refuses it (|d m_f / d ln p|
    # ~3 kg over at most ln 2, the family's ~0.02 kg per unit ln p), refines the step and
    # the walk goes on along its family to p = 64 (997.0391 kg)
    m_f, p, smooth, landed = _walk_from_p8(leg_at_p8, monkeypatch)
    assert landed and p == 64.0
    assert m_f == pytest.approx(997.0391, abs=1e-3)
    assert smooth[32.0] == pytest.approx(997.0305, abs=1e-3)
    steps = np.diff([smooth[k] for k in sorted(smooth)])
    assert max(abs(steps)) < 0.2                        # kg: no 3 kg step on the way
    # without the guard the walk takes the landing and ends on the other extremal
    m_jump, p_jump, smooth_jump, landed = _walk_from_p8(leg_at_p8, monkeypatch, max_jump=math.inf)
    assert landed and smooth_jump[32.0] == pytest.approx(OTHER["m_f_kg"], abs=1e-3)
    assert m_jump < m_f - 3.0
    # the real walk with the step control under which Newton may land there on its own
    # (which it does is the host's last bits): guarded, it ends on its family either way
    m_own, p_own, smooth_own, _ = _walk_from_p8(leg_at_p8, regrow=1.5)
    assert p_own == 64.0 and m_own == pytest.approx(m_f, abs=1e-6)
    assert max(abs(np.diff([smooth_own[k] for k in sorted(smooth_own)]))) < 0.2
