"""The multistep strategy's candidates: the population's best row, then the best rows of other
basins among every row the DE evaluated, then the population's next distinct rows."""
import numpy as np

from orbit_opt.strategies import multistep

SPAN = np.array([100.0, 10.0])


def _archive(*batches):
    return [(np.array(r, float), np.array(c, float)) for r, c in batches]


def test_the_second_candidate_comes_from_another_basin_of_the_archive():
    # the population sits in one basin (t0 ~ 60); an early row at t0 ~ 10 ranked lower
    pop = np.array([[60.0, 5.0], [67.0, 5.1], [53.0, 4.9]])
    costs = np.array([-10.0, -9.9, -9.8])
    archive = _archive(([[10.0, 9.0], [12.0, 1.0], [60.0, 5.0]],
                        [-8.0, multistep.FAILED_COST, -10.0]),
                       ([[67.0, 5.1], [53.0, 4.9]], [-9.9, -9.8]))
    c = multistep._spread(archive, pop, costs, 2, SPAN)
    assert [list(x) for x in c] == [[60.0, 5.0], [10.0, 9.0]]
    # three candidates: the third is the population's next distinct row
    c3 = multistep._spread(archive, pop, costs, 3, SPAN)
    assert [list(x) for x in c3] == [[60.0, 5.0], [10.0, 9.0], [67.0, 5.1]]


def test_one_basin_falls_back_to_the_population_and_failed_rows_never_count():
    pop = np.array([[60.0, 5.0], [66.0, 5.0], [58.0, 5.0]])
    costs = np.array([-10.0, -9.9, -9.8])
    # the far row failed (FAILED_COST): not a basin
    archive = _archive(([[10.0, 9.0], [60.0, 5.0], [66.0, 5.0]],
                        [multistep.FAILED_COST, -10.0, -9.9]))
    c = multistep._spread(archive, pop, costs, 2, SPAN)
    assert [list(x) for x in c] == [[60.0, 5.0], [66.0, 5.0]]
    assert [list(x) for x in multistep._spread(archive, pop, costs, 1, SPAN)] == [[60.0, 5.0]]
    # nothing converged: no candidate
    assert multistep._spread(_archive(([[1.0, 1.0]], [multistep.FAILED_COST])),
                             pop[:1], np.array([multistep.FAILED_COST]), 2, SPAN) == []


def test_first_guesses_take_the_first_places_then_the_usual_candidates():
    pop = np.array([[60.0, 5.0], [67.0, 5.1], [53.0, 4.9]])
    costs = np.array([-10.0, -9.9, -9.8])
    archive = _archive(([[10.0, 9.0], [30.0, 2.0], [60.0, 5.0]], [-8.0, -7.0, -10.0]),
                       ([[67.0, 5.1], [53.0, 4.9]], [-9.9, -9.8]))
    guess = [np.array([30.0, 2.0])]       # ranked below the population's best: routed anyway
    c = multistep._spread(archive, pop, costs, 3, SPAN, chosen=guess)
    assert [list(x) for x in c] == [[30.0, 2.0], [60.0, 5.0], [10.0, 9.0]]
    assert [list(x) for x in multistep._spread(archive, pop, costs, 1, SPAN, chosen=guess)] \
        == [[30.0, 2.0]]


def test_a_guess_whose_energy_row_failed_is_not_routed_and_is_named():
    notes = []
    rows = [np.array([1.0, 2.0]), np.array([3.0, 4.0])]
    cost_of = multistep._cost_of(_archive(([r.tolist() for r in rows],
                                           [-5.0, multistep.FAILED_COST])))
    out = multistep._converged_guesses(rows, cost_of, notes)
    assert [list(x) for x in out] == [[1.0, 2.0]]
    assert len(notes) == 1 and "search.guesses[1]" in notes[0]


def test_a_phase_spanning_its_period_is_measured_the_short_way_round():
    # chi = (TOF, phase); the phase's bounds [0, 10] span one period: 0.2 and 9.9 are 0.3 apart
    span = np.array([100.0, 10.0])
    period = np.array([np.nan, 10.0])
    pop = np.array([[50.0, 0.2], [50.0, 9.9], [50.0, 5.0]])
    costs = np.array([-10.0, -9.9, -9.8])
    archive = _archive((pop.tolist(), costs.tolist()))
    plain = multistep._spread(archive, pop, costs, 2, span)
    assert [list(x) for x in plain] == [[50.0, 0.2], [50.0, 9.9]]       # a false second basin
    wrapped = multistep._spread(archive, pop, costs, 2, span, period=period)
    assert [list(x) for x in wrapped] == [[50.0, 0.2], [50.0, 5.0]]
