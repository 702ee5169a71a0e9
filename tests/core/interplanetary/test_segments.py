"""Paper 001: long legs cut by free points inside the fixed-chi solve (interplanetary/
segments.py) and the NLP evaluator that tracks one bang-bang family over chi with them."""
from __future__ import annotations

import numpy as np
import pytest

from orbit_opt.interplanetary.chain_shooting import ChainNode, ChainProblem, MultiShooter
from orbit_opt.interplanetary import earth_mars, multileg, segments
from orbit_opt.interplanetary.cases import PAPER_SOLUTIONS, by_name

DAY = 86400.0


def test_segment_counts_and_cut_epochs():
    assert segments.segment_counts([500.0, 200.0, 199.0, 401.0], 200.0) == (3, 1, 1, 3)
    assert segments.segment_counts([500.0, 20.0], None) == (1, 1)
    nodes = (ChainNode("departure", 0.0, (1.5e8, 0, 0), (0, 30, 0)),
             ChainNode("rendezvous", 300 * DAY, (0, 1.5e8, 0), (-30, 0, 0), stay_s=60 * DAY,
                       r_out_km=(-1.5e8, 0, 0), v_out_km_s=(0, -30, 0)),
             ChainNode("rendezvous", 660 * DAY, (0, -1.5e8, 0), (30, 0, 0)))
    cp = ChainProblem(nodes, 2000.0, 0.15, 3000.0, 1.32712440018e11)
    cps, index = segments.segmented(cp, (3, 2))
    assert index == (0, 3, 5)
    assert [n.type for n in cps.nodes] == ["departure", "free_point", "free_point", "rendezvous",
                                           "free_point", "rendezvous"]
    # cuts at i/n of each leg; the second leg starts after the stay
    assert [n.t_s / DAY for n in cps.nodes] == pytest.approx([0, 100, 200, 300, 510, 660])
    with pytest.raises(ValueError):
        segments.segmented(cp, (3,))


def test_cut_chain_gives_the_same_bang_bang_solution():
    """Earth-Mars as a one-leg chain: the route's solution lifted onto 3 segments (500 d TOF
    bound / 200 d) is the same extremal: m_f, switch times and leg start to round-off."""
    pb = earth_mars()
    chi = np.array(PAPER_SOLUTIONS[pb.name]["chi"])
    sol = multileg.solve_at(pb, chi)
    assert sol.converged and sol.law == "bang_bang"
    ev = multileg.ChainEvaluator(pb)
    assert ev.counts == (3,)
    cut = ev.lift(chi, sol)
    assert cut is not None and cut.node_index == (0, 3)
    assert len(cut.z) == len(sol.z) + 2 * 14           # two free points of 14 unknowns
    assert cut.residual_norm < 1e-10
    assert cut.m_f_kg == pytest.approx(sol.m_f_kg, abs=1e-8)
    assert np.allclose(cut.switch_times_s, sol.switch_times_s, atol=1.0)   # s
    assert len(cut.legs) == 1 and np.allclose(cut.legs[0]["x0"], sol.legs[0]["x0"])
    assert cut.legs[0]["xf"][6] == pytest.approx(sol.legs[0]["xf"][6], abs=1e-8)
    # the costate gradient through the merged leg records is the single-chain one
    g0 = multileg.costate_time_gradient(pb, chi, sol)
    g1 = multileg.costate_time_gradient(pb, chi, cut)
    assert np.allclose(g0, g1, rtol=1e-6, atol=1e-8)


def test_gtoc3_cut_chain_tracks_the_step_the_whole_legs_do_not():
    """GTOC3 at Table 4's chi (one full route, ~15 s): the first SLSQP step of the old NLP
    (chi + dm_f/dchi, t0 -0.8 d). Warm from the paper-chi solution, the exact bang-bang
    Newton on the whole 1.2-1.9 year legs does not converge (condition ~1e7: a chi step of
    0.04 d already leaves its basin); on legs cut to <= 200 d it does, on the same family
    (23 switches) and higher m_f."""
    pb = by_name("gtoc3")
    chi0 = np.array(PAPER_SOLUTIONS[pb.name]["chi"])
    g = np.array([-0.805, -0.560, -0.350, -0.0846, 0.1227, -0.0234, -0.560, -0.1412, -0.0773,
                  4.4e-5])                    # dm_f/dchi at chi0 (docs/results/paper001.md)
    sol = multileg.solve_at(pb, chi0)
    assert sol.converged and sol.law == "bang_bang"
    assert sol.m_f_kg == pytest.approx(1596.245, abs=2e-3)
    chi1 = chi0 + g
    whole = multileg.ChainEvaluator(pb, max_segment_days=None, path_steps=0)
    whole.last, whole.last_chi = sol, chi0.copy()
    assert not whole.solve(chi1).converged
    cut = multileg.ChainEvaluator(pb, path_steps=0)
    assert cut.counts == (3, 4, 3, 3, 5)
    cut.last, cut.last_chi = sol, chi0.copy()
    s1 = cut.solve(chi1)
    assert s1.converged and s1.law == "bang_bang" and s1.residual_norm < 1e-10
    assert len(s1.switch_times_s) == 23
    assert s1.m_f_kg == pytest.approx(1597.593, abs=2e-3)
    # an exact solution: re-propagate the cut chain from its unknowns
    cps, _ = multileg.segmented_chain(pb, chi1, cut.counts)
    F = MultiShooter(cps, "bang_bang").residual(s1.z)[0]
    assert np.linalg.norm(F) < 1e-10


def test_nlp_wall_time_budget_ends_with_the_best_exact_point():
    """multileg.optimise with a budget: when it runs out the NLP returns the best converged
    (exact bang-bang) point so far and says so; the pipeline's search section carries it."""
    from orbit_opt.errors import ProblemError
    from orbit_opt.interplanetary.request import two_body_from_dict
    pb = earth_mars()
    chi = np.array(PAPER_SOLUTIONS[pb.name]["chi"])
    res = multileg.optimise(pb, chi, maxiter=20, max_wall_s=1e-3)
    assert res.message.startswith("stopped: wall-time budget")
    assert res.solution.converged and res.solution.law == "bang_bang"
    assert np.allclose(res.chi, chi)
    # the chain route's extremal at chi (here not single shooting's 1295.37 kg one)
    assert res.m_f_kg == pytest.approx(multileg.solve_at(pb, chi).m_f_kg, abs=1e-6)
    base = {"name": pb.name, "definition": pb.to_dict(), "dynamics": "two_body_cartesian"}
    p = two_body_from_dict({**base, "search": {"nlp_iterations": 5, "nlp_max_wall_s": 60.0}})
    assert (p.search.nlp_iterations, p.search.nlp_max_wall_s) == (5, 60.0)
    with pytest.raises(ProblemError):
        two_body_from_dict({**base, "search": {"nlp_max_wall_s": 0.0}})
    with pytest.raises(ProblemError):
        two_body_from_dict({**base, "search": {"nlp_iterations": -1}})


@pytest.mark.parametrize("name", ["paper001-earth-venus", "paper001-earth-apophis-earth",
                                  "paper001-gtoc3"])
def test_stored_chain_record_resumes_as_the_same_solution(name):
    """resume.py: a stored record's legs -> unknowns on the cut chain; one exact bang-bang
    Newton check holds and gives the stored m_f and switches (the NLP can resume there)."""
    from orbit_opt.interplanetary import resume, store as solution_io
    pb = by_name(name)
    rec = solution_io.load(name)
    chi, sol = resume.solution(pb, rec, multileg.segment_counts(pb))
    assert sol.converged and sol.law == "bang_bang" and sol.residual_norm < 1e-10
    assert sol.m_f_kg == pytest.approx(rec["m_f_kg"], abs=1e-6)
    assert np.allclose(np.array(sol.switch_times_s) / DAY, rec["switch_times_mjd2000"], atol=1e-4)
    assert len(sol.legs) == len(rec["legs"])
