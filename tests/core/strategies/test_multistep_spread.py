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
