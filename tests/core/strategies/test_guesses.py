"""search.guesses: first guesses of chi in a problem, checked against chi's names and bounds,
put into the DE's first population."""
import numpy as np
import pytest

from orbit_opt import catalogue
from orbit_opt.errors import ProblemError
from orbit_opt.search.de import DifferentialEvolution

TABLE4 = {"t0_mjd2000": 6566.1, "tof_0_days": 580.0, "tof_1_days": 641.2, "tof_2_days": 440.8,
          "tof_3_days": 567.1, "tof_4_days": 682.1, "stay_1_days": 88.1, "stay_3_days": 320.0,
          "stay_4_days": 294.8, "rp_2_km": 6678.137}


def _with(guesses):
    import json
    return catalogue.builtin("paper001-gtoc3").with_overrides(
        [f"search.guesses={json.dumps(guesses)}"])


def test_a_guess_with_every_chi_name_in_bounds_is_kept():
    assert _with([TABLE4]).search.guesses == [TABLE4]


@pytest.mark.parametrize("guess, field", [
    ({k: v for k, v in TABLE4.items() if k != "rp_2_km"}, "search.guesses[0]: missing"),
    ({**TABLE4, "tof_9_days": 1.0}, "search.guesses[0]: unknown"),
    ({**TABLE4, "rp_2_km": 1000.0}, "search.guesses[0].rp_2_km: 1000.0 is outside"),
])
def test_a_bad_guess_is_refused_naming_its_field(guess, field):
    with pytest.raises(ProblemError, match=field.replace("[", r"\[").replace("]", r"\]")):
        _with([guess])


def test_cr3bp_guesses_are_checked_against_its_own_chi():
    p = catalogue.builtin("paper001-l1halo-l2halo")
    with pytest.raises(ProblemError, match=r"missing \['tof', 'tau_h1', 'tau_h2'\]"):
        p.with_overrides(['search.guesses=[{"x": 1}]'])


def test_more_guesses_than_the_population_are_refused():
    with pytest.raises(ProblemError, match="search.guesses: 17 guesses"):
        _with([TABLE4] * 17)


def test_initial_rows_replace_the_first_rows_and_leave_the_rest_as_drawn():
    lo, hi = np.zeros(3), np.ones(3)
    plain = DifferentialEvolution(lo, hi, population=6, seed=4).population
    guessed = DifferentialEvolution(lo, hi, population=6, seed=4,
                                    initial_rows=[[0.5, 0.5, 0.5], [2.0, 0.1, 0.2]]).population
    assert guessed[0].tolist() == [0.5, 0.5, 0.5]
    assert guessed[1].tolist() == [1.0, 0.1, 0.2]          # clipped to the box
    assert np.array_equal(guessed[2:], plain[2:])
    with pytest.raises(ValueError, match="7 initial rows"):
        DifferentialEvolution(lo, hi, population=6, initial_rows=np.zeros((7, 3)))
