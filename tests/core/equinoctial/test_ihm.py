"""Core library (no ROS graph): problems, DE, cost, archive."""

import json

import numpy as np
import pytest

from orbit_opt import catalogue
from orbit_opt.equinoctial.archive import Archive
from orbit_opt.equinoctial.cost import J_PENALTY, TransferEvaluator
from orbit_opt.equinoctial.problem import problem_from_dict, problem_from_json
from orbit_opt.errors import ProblemError
from orbit_opt.propagation.status import Status
from orbit_opt.registry import any_problem_from_dict
from orbit_opt.search.de import DifferentialEvolution


def _global_dict():
    return catalogue.builtin("paper000-global").to_dict()


def test_canonical_units_match_the_paper():
    p = catalogue.builtin("paper000-global")
    assert p.units.tu_s == pytest.approx(806.81, abs=0.01)           # "1 TU = 806.8 s"
    assert p.u_max == pytest.approx(0.0340195, rel=1e-5)              # 1000 N / 3000 kg
    assert p.c == pytest.approx(0.496195, rel=1e-5)                   # 3922.6 m/s
    assert p.spacecraft.max_thrust_n / p.spacecraft.initial_mass_kg == pytest.approx(0.3333, 1e-3)


def test_builtin_catalogue_and_json_roundtrip():
    names = catalogue.builtin_names()
    assert names[:5] == ["paper000-reference", "paper000-global", "paper000-500N",
                         "paper000-100N", "paper000-10N"]
    assert {"paper001-earth-mars", "paper001-earth-venus",
            "paper001-earth-apophis-earth"} <= set(names[5:])
    for n in names:
        p = catalogue.builtin(n)
        again = (problem_from_json(p.to_json()) if n.startswith("paper000")
                 else any_problem_from_dict(json.loads(p.to_json())))
        assert again.to_dict() == p.to_dict() and type(again) is type(p)
    assert {"paper001-l1halo-l2halo", "paper001-circular-l1halo"} <= set(names[5:])
    assert catalogue.builtin("paper001-l1halo-l2halo").dynamics == "cr3bp"
    assert catalogue.builtin("paper000-reference").bounds["tf_s"] == [10000.0, 25000.0]
    assert catalogue.builtin("paper000-global").bounds["tf_s"] == [20000.0, 40000.0]
    assert catalogue.builtin("paper000-100N").cost_variant == "eq31_lambda7_x100"
    assert catalogue.builtin("paper000-10N").cost_variant == "plain_hf"
    with pytest.raises(ProblemError, match="unknown problem"):
        catalogue.builtin("paper001-mars")


@pytest.mark.parametrize("path, value, field", [
    (("initial_orbit", "e"), 1.0, "initial_orbit.e"),
    (("final_orbit", "e"), -0.1, "final_orbit.e"),
    (("final_orbit", "a_km"), float("nan"), "final_orbit.a_km"),
    (("spacecraft", "max_thrust_n"), 0.0, "spacecraft.max_thrust_n"),
    (("spacecraft", "initial_mass_kg"), -3.0, "spacecraft.initial_mass_kg"),
    (("spacecraft", "exhaust_velocity_m_s"), "fast", "spacecraft.exhaust_velocity_m_s"),
    (("bounds", "tf_s"), [40000.0, 20000.0], "bounds.tf_s"),
    (("bounds", "lambda1_0"), [float("nan"), 1.0], "bounds.lambda1_0"),
    (("cost_variant",), "eq99", "cost_variant"),
    (("de", "population"), 0, "de.population"),
    (("de", "f"), 3.0, "de.f"),
    (("de", "integration_tolerance"), 1e-2, "de.integration_tolerance"),
])
def test_validation_names_the_field(path, value, field):
    d = _global_dict()
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    with pytest.raises(ProblemError) as exc:
        problem_from_dict(d)
    assert field in str(exc.value)


def test_unknown_fields_and_parameters_are_rejected():
    d = _global_dict()
    d["spacecraft"]["isp_s"] = 300
    with pytest.raises(ProblemError, match=r"spacecraft\.isp_s: unknown field"):
        problem_from_dict(d)
    d = _global_dict()
    d["bounds"]["lambda6_0"] = [-1, 1]
    with pytest.raises(ProblemError, match="lambda6_0"):
        problem_from_dict(d)
    with pytest.raises(ProblemError, match="invalid JSON"):
        problem_from_json("{not json")


def test_overrides():
    p = catalogue.builtin("paper000-global")
    q = p.with_overrides(["de.seed=7", "bounds.tf_s=21000,30000", "de.self_adaptive=true"])
    assert q.de.seed == 7 and q.bounds["tf_s"] == [21000.0, 30000.0] and q.de.self_adaptive
    assert p.de.seed == 1
    with pytest.raises(ProblemError, match="unknown field"):
        p.with_overrides(["de.sead=7"])
    with pytest.raises(ProblemError, match="cannot parse"):
        p.with_overrides(["de.population=lots"])


def test_all_coast_plateau_value():
    """A trajectory that never thrusts keeps the initial orbit: J_mod = |psi(x0)| = 0.827."""
    ev = TransferEvaluator(catalogue.builtin("paper000-global"))
    chi = [0.0, 0.0, 0.0, 0.0, 0.01, -1.0, 0.3, 25000.0]   # S < 0 throughout: lambda7 < 0 dominates
    e = ev.evaluate(chi)
    assert e.status == Status.OK and e.powered_arcs == 0 and e.x7f == 1.0
    assert e.j_mod == pytest.approx(0.8270783, abs=1e-6)


def test_costate_scale_invariance_of_unit_costate_cost():
    ev = TransferEvaluator(catalogue.builtin("paper000-global"))
    rng = np.random.default_rng(2)
    p = ev.problem
    for _ in range(20):
        chi = rng.uniform(p.lower, p.upper)
        e1 = ev.evaluate(chi)
        scaled = chi.copy()
        scaled[:6] *= 0.37
        e2 = ev.evaluate(scaled)
        assert e1.status == e2.status
        if e1.status == Status.OK:
            assert e2.j_mod == pytest.approx(e1.j_mod, rel=1e-9)


def test_guards_give_finite_penalties_and_status():
    ev = TransferEvaluator(catalogue.builtin("paper000-global"))
    rng = np.random.default_rng(0)
    p = ev.problem
    J, R, S = ev.batch(rng.uniform(p.lower, p.upper, size=(200, 8)))
    assert np.all(np.isfinite(J))
    assert set(np.unique(S)) <= {int(s) for s in Status}
    assert np.all(J[S != 0] == J_PENALTY)
    assert (S == Status.MASS_FLOOR).any()
    bad = ev.evaluate([np.nan] * 8)
    assert bad.status == Status.INVALID_INPUT and bad.j_mod == J_PENALTY


def test_de_is_deterministic_and_batch_split_invariant():
    ev = TransferEvaluator(catalogue.builtin("paper000-global"))
    p = ev.problem

    def run(split):
        de = DifferentialEvolution(p.lower, p.upper, population=12, max_generations=3, seed=4)

        def batch(rows):
            parts = np.array_split(rows, split)
            return np.concatenate([ev.batch(part)[0] for part in parts if len(part)])
        g = de.run(batch)
        return g.population.copy(), g.costs.copy(), g.evaluations
    a, b = run(1), run(5)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2] == 12 + 3 * 11


def test_de_operators_follow_section_4_2():
    lo, hi = np.zeros(8), np.ones(8)
    de = DifferentialEvolution(lo, hi, population=10, f=1.9, cr=0.7, seed=3)
    idx, rows = de.ask()
    assert len(rows) == 10
    de.tell(np.arange(10, dtype=float))        # individual 0 is the best
    idx, trials = de.ask()
    assert 0 not in idx and len(idx) == 9        # the best is not mutated
    assert np.all(trials >= 0) and np.all(trials <= 1)   # clipped to the bounds
    # exponential crossover: the components taken from the mutant form one cyclic run
    for i, t in zip(idx, trials):
        changed = np.flatnonzero(t != de.population[i])
        if 0 < len(changed) < 8:
            mask = np.zeros(8, bool)
            mask[changed] = True
            runs = np.sum(mask & ~np.roll(mask, 1))
            assert runs == 1
    # stop rules
    d2 = DifferentialEvolution(lo, hi, population=5, tolerance=0.5, seed=1)
    d2.ask()
    assert d2.tell(np.array([0.1, 1, 1, 1, 1.0])).stop_reason == "tolerance"
    d3 = DifferentialEvolution(lo, hi, population=5, stagnation_window=2, tolerance=0, seed=1)
    d3.ask()
    d3.tell(np.ones(5))
    reasons = []
    for _ in range(3):
        d3.ask()
        reasons.append(d3.tell(np.full(4, 2.0)).stop_reason)
    assert reasons[-1] == "stagnation"
    with pytest.raises(ValueError):
        DifferentialEvolution(hi, lo)


def test_archive_keeps_distinct_converged_solutions():
    from orbit_opt.equinoctial.cost import Evaluation
    a = Archive(tolerance=1e-8)

    def ev(x7f, arcs, j=1e-10, status=Status.OK):
        return Evaluation(j, status, np.zeros(7), x7f=x7f, powered_arcs=arcs)
    assert a.add(np.zeros(8), ev(0.17, 4))
    assert not a.add(np.zeros(8), ev(0.17 + 1e-7, 4))      # same transfer
    assert a.add(np.zeros(8), ev(0.12, 6))                 # transfer 3-like
    assert not a.add(np.zeros(8), ev(0.2, 4, j=1e-3))      # not converged
    assert not a.add(np.zeros(8), ev(0.2, 4, status=Status.MASS_FLOOR))
    assert [e.evaluation.x7f for e in a.entries] == [0.17, 0.12]


def test_candidates_are_distinct_and_spread_over_ranks():
    from orbit_opt.equinoctial.campaign import distinct_candidates
    from orbit_opt.search.de import Generation
    rng = np.random.default_rng(1)
    pop = rng.random((50, 8))
    pop[10] = pop[3] + 1e-6          # a near-duplicate of a better individual
    costs = np.linspace(0.1, 1.0, 50)
    costs[49] = J_PENALTY            # penalised individuals are never polished
    g = Generation(5, pop, costs, 0, 0)
    c = distinct_candidates(g, 5)
    assert len(c) == 5
    picked = [int(np.argmin(np.abs(pop - x).sum(1))) for x in c]
    assert picked[0] == 0 and 10 not in picked and 49 not in picked
    assert picked == sorted(picked) and picked[-1] >= 45
    assert len(distinct_candidates(g, 100)) == 48


def test_pooled_snapshots_keep_the_spread_of_a_collapsed_population():
    from orbit_opt.equinoctial.campaign import distinct_candidates, pooled
    from orbit_opt.search.de import Generation
    rng = np.random.default_rng(2)
    collapsed = np.tile(rng.random(8), (50, 1))          # the last generation: one point
    final = Generation(3000, collapsed, np.full(50, 0.1), 0, 0)
    assert len(distinct_candidates(final, 10)) == 1
    early = rng.random((50, 8))
    g = pooled(final, [(early, np.linspace(0.2, 0.8, 50))])
    assert g.population.shape == (100, 8) and g.best_cost == pytest.approx(0.1)
    c = distinct_candidates(g, 10, pool_fraction=1 / 3)
    assert len(c) == 10                                   # best third of 51 distinct, spread
    picked_costs = sorted(float(g.costs[int(np.argmin(np.abs(g.population - x).sum(1)))])
                          for x in c)
    assert picked_costs[0] == pytest.approx(0.1) and picked_costs[-1] <= 0.2 + 17 / 49 * 0.6
