"""Issue 13: a paper 001 route answer is re-propagated in the manager before it can become a
result (orbit_opt.verify.interplanetary, hand-written equations under scipy's DOP853)."""
import copy

import pytest

from orbit_opt.interplanetary import store as solution_io
from orbit_opt.verify.interplanetary import check_record

NAMES = ["paper001-earth-mars", "paper001-earth-venus", "paper001-earth-apophis-earth",
         "paper001-gtoc3"]


@pytest.mark.parametrize("name", NAMES)
def test_stored_records_pass(name):
    assert check_record(solution_io.load(name)) == []


@pytest.mark.parametrize("name", NAMES)
def test_a_record_with_a_wrong_mass_or_costate_fails(name):
    rec = solution_io.load(name)
    bad = copy.deepcopy(rec)
    bad["m_f_kg"] += 5.0
    assert any("reported m_f" in p for p in check_record(bad))
    bad = copy.deepcopy(rec)
    bad["legs"][-1]["lambda0"][3] *= 1.001
    assert any("misses" in p for p in check_record(bad))
    bad = copy.deepcopy(rec)
    del bad["legs"][0]["x0"]
    assert check_record(bad)[0].startswith("record unreadable")
