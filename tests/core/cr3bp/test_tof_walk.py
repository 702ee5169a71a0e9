"""The fuel start along TOF (cr3bp/tof_walk.py): when the fuel start at p = 1 fails at a
candidate's chi, the energy solution is walked toward the TOF upper bound and the fuel start
tried after each step.

The candidate (tests/support/data/cr3bp_circular_tof_walk_candidate.json) is a DE candidate of the
circular case (search seed 7) whose fuel start fails at its own TOF (45.30 d) and converges
at 46.48 d, two steps on (measured 2026-12-15); the route then reaches bang-bang."""
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from paths import DATA

from orbit_opt import catalogue
from orbit_opt.verify import cr3bp as check
from orbit_opt.cr3bp import tof_walk
from orbit_opt.cr3bp.leg import CR3BPRouteOptions
from orbit_opt.cr3bp import work as cr3bp_work

CAND = json.loads((Path(DATA) /
                   "cr3bp_circular_tof_walk_candidate.json").read_text())


@pytest.fixture(scope="module")
def case():
    problem = catalogue.builtin(CAND["problem"])
    tp, leg = cr3bp_work.SOLVERS.get(problem)
    k = cr3bp_work.n_chi(problem)
    p = np.array(CAND["params"], float)
    return problem, tp, leg, p[:k], p[k:]


@pytest.fixture(scope="module")
def flown(case):
    _, tp, leg, chi, ze = case
    return tof_walk.fly(tp, leg, chi, ze, CR3BPRouteOptions())


def test_the_fuel_start_fails_at_the_candidates_own_tof(case):
    _, tp, leg, chi, ze = case
    f = tof_walk.fly(tp, leg, chi, ze, replace(CR3BPRouteOptions(), tof_walk_steps=0))
    assert f.z is None and not f.walked
    assert f.tries == [(float(chi[0]), True, False)]
    np.testing.assert_array_equal(f.chi, chi)


def test_the_walk_flies_at_a_longer_tof_inside_the_box(case, flown):
    _, tp, leg, chi, ze = case
    assert flown.z is not None and flown.walked
    assert chi[0] < flown.chi[0] <= tp.upper()[0]
    np.testing.assert_array_equal(flown.chi[1:], chi[1:])       # only TOF moves
    tofs = [t for t, _, _ in flown.tries]
    assert tofs[0] == chi[0] and np.all(np.diff(tofs) > 0)
    assert [f for _, _, f in flown.tries] == [False] * (len(tofs) - 1) + [True]
    x0, xf, tof = tp.boundary(flown.chi)
    F, pr = leg.residual(x0, xf, tof, flown.z, "fuel_exp", 1.0)
    assert pr.ok and np.linalg.norm(F) < 1e-10                 # a p = 1 solution at that TOF
    assert tof == flown.chi[0]


def test_the_route_job_reaches_bang_bang_from_the_walked_start(case, flown):
    problem, tp, _, chi, ze = case
    problem = problem.with_overrides(["search.nlp_rounds=0"])
    msgs = []
    r = cr3bp_work.route_job(problem, np.r_[chi, ze], lambda *a, **k: msgs.append((a, k)))
    assert r.record is not None, r.note
    assert r.values["bang_bang"] == 1.0 and r.values["tof_walk_steps"] == len(flown.tries) - 1
    np.testing.assert_allclose(r.record["chi"]["tof"] if isinstance(r.record["chi"], dict)
                               else r.record["chi"][0], flown.chi[0], rtol=0, atol=1e-12)
    walk = r.record["fuel_start_tof_walk"]
    assert walk["tries"][-1][2] and not walk["tries"][0][2]
    assert abs(walk["from_tof_days"] - tp.constants.tu_to_days(chi[0])) < 1e-9
    assert "TOF walk" in msgs[0][1]["note"]
    assert check.check_record(r.record) == []          # re-propagates, boundary conditions met
