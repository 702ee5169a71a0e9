"""The manager's answer audit (orbit_opt_nodes/audit.py) as pure functions."""
import numpy as np

from orbit_opt_nodes import audit


def test_disagree_tolerates_rounding_and_matches_nan_and_inf():
    a = np.array([[1.0, np.nan], [np.inf, 2.0], [3.0, 4.0]])
    b = a.copy()
    b[2, 1] *= 1 + 1e-9                     # two honest CPUs: last bits
    assert not audit.disagree(a, b).any()


def test_disagree_flags_a_wrong_row_and_opposite_infinities():
    a = np.array([[1.0, 2.0], [np.inf, 0.0], [5.0, 6.0]])
    b = np.array([[1.0, 2.0], [-np.inf, 0.0], [5.0, 6.01]])
    assert audit.disagree(a, b).tolist() == [False, True, True]


def test_select_takes_the_best_row_and_a_row_of_every_evaluator_repeatably():
    costs = np.array([5.0, 1.0, np.inf, 3.0, 2.0, 4.0])
    producers = np.array([0, 0, 0, 1, 1, 1])
    picked = audit.select(costs, producers, generation=3)
    assert 1 in picked                                   # the best row
    assert (producers[picked] == 1).any() and (producers[picked] == 0).any()
    assert picked.tolist() == audit.select(costs, producers, generation=3).tolist()
    assert len(audit.select(np.full(6, np.inf), producers, generation=3)) == 2
