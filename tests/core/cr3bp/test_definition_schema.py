"""The CR3BP definition as one pydantic schema (cr3bp.definition.DEFINITION), and derived
values that follow what they derive from: a phase bound a definition leaves out is derived
from the definition as it stands (after every override), a bound the user gave is kept.

Measured bug (before): the built-in halo-to-halo case with
`--set definition.departure.libration_point=L2` kept tau_h1_bounds [0, 2.7459] TU, the old L1
halo's period, while the new L2 halo's period is 3.4086 TU."""
import copy
import math
from types import SimpleNamespace

import numpy as np
import pytest
from cr3bp_reference import ref_gravity
from pydantic import TypeAdapter
from scipy.integrate import solve_ivp

from orbit_opt import catalogue
from orbit_opt.cr3bp import EARTH_MOON, halo, store
from orbit_opt.cr3bp.definition import (
    DEFINITION,
    derived_values,
    from_definition,
    optional_definition_keys,
    to_definition,
)
from orbit_opt.cr3bp.problem import HaloSpec
from orbit_opt.cr3bp.request import cr3bp_from_dict
from orbit_opt.errors import ProblemError
from orbit_opt.schema import FieldError

L1L2, CIRC, GTO = "paper001-l1halo-l2halo", "paper001-circular-l1halo", "paper001-gto-l1halo"
AZ_L2 = 10000.0          # km: an L2 halo exists there (the family ends near 29 000 km)


def _definition(name):
    return copy.deepcopy(catalogue.builtin(name).definition)


def _reference_period(point, az_km):
    """T_h of the (point, A_z) halo [TU], checked independently: the orbit's state0
    propagated by a separate CR3BP (scipy DOP853, tests/support/cr3bp_reference's gravity)
    over T_h comes back to itself, and it lies on the libration point's side of the Moon."""
    h = halo.halo_orbit(point, az_km)
    mu = EARTH_MOON.mu
    s0 = np.array(h.state0)

    def f(t, s):
        return np.concatenate([s[3:6], ref_gravity(s[:3], mu)[0]
                               + np.array([2 * s[4], -2 * s[3], 0.0])])
    end = solve_ivp(f, (0.0, h.T_h), s0, method="DOP853", rtol=1e-13, atol=1e-14).y[:, -1]
    assert np.max(np.abs(end - s0)) < 1e-8
    assert (s0[0] > 1.0 - mu) == (point == "L2")                 # beyond the Moon: L2
    assert abs(s0[2]) * EARTH_MOON.length_km == pytest.approx(az_km, rel=1e-9)
    return h.T_h


# ---------------------------------------------------------------------- derived bounds follow

def test_the_issue_override_of_the_departure_point_moves_its_phase_bounds():
    base = catalogue.builtin(L1L2)
    assert base.transfer.tau_h1_bounds == (0.0, _reference_period("L1", 8000.0))
    p = base.with_overrides(["definition.departure.libration_point=L2"])
    T2 = _reference_period("L2", 8000.0)
    assert T2 == pytest.approx(3.4086, abs=1e-4)
    assert p.transfer.tau_h1_bounds == (0.0, T2) == p.transfer.tau_h2_bounds
    assert "tau_h1_bounds" not in p.definition and "tau_h2_bounds" not in p.definition


def test_a_new_halo_by_override_gives_bounds_of_one_period_of_it():
    p = catalogue.builtin(L1L2).with_overrides(["definition.departure.libration_point=L2",
                                                f"definition.departure.az_km={AZ_L2}"])
    T = _reference_period("L2", AZ_L2)
    tp = p.transfer
    assert tp.departure == HaloSpec("L2", AZ_L2) and tp.halo1.T_h == T
    assert tp.tau_h1_bounds == (0.0, T) and tp.lower()[1] == 0.0 and tp.upper()[1] == T
    assert tp.tau_h2_bounds == (0.0, _reference_period("L2", 8000.0))     # unchanged halo
    assert "tau_h1_bounds" not in p.definition                 # the definition: as given
    assert derived_values(p.definition)["tau_h1_bounds"] == [0.0, T]
    assert tp.derived == ("tau_h1_bounds", "tau_h2_bounds")
    # the override of the arrival halo moves the arrival bound in the other cases too
    for name, key in ((CIRC, "tau_h_bounds"), (GTO, "tau_h_bounds")):
        q = catalogue.builtin(name).with_overrides(["definition.arrival.libration_point=L2",
                                                    f"definition.arrival.az_km={AZ_L2}"])
        assert getattr(q.transfer, key) == (0.0, T) and key not in q.definition


def test_a_bound_the_user_gave_is_kept_after_a_halo_override():
    given = catalogue.builtin(L1L2).with_overrides(["definition.tau_h1_bounds=0.2,0.5"])
    assert given.definition["tau_h1_bounds"] == [0.2, 0.5]
    for p in (given.with_overrides(["definition.departure.libration_point=L2",
                                    f"definition.departure.az_km={AZ_L2}"]),
              catalogue.builtin(L1L2).with_overrides(
                  ["definition.departure.libration_point=L2", "definition.tau_h1_bounds=0.2,0.5",
                   f"definition.departure.az_km={AZ_L2}"])):
        tp = p.transfer
        assert tp.tau_h1_bounds == (0.2, 0.5) and p.definition["tau_h1_bounds"] == [0.2, 0.5]
        assert tp.halo1.T_h == _reference_period("L2", AZ_L2) and tp.derived == ("tau_h2_bounds",)
        assert "tau_h1_bounds" not in derived_values(p.definition)


def test_a_derived_bound_follows_tau_max():
    p = catalogue.builtin(GTO).with_overrides(["definition.departure.tau_max=10.0"])
    assert p.transfer.tau_s_bounds == (0.0, 10.0) and "tau_s_bounds" not in p.definition
    q = catalogue.builtin(GTO).with_overrides(["definition.tau_s_bounds=1,18"])
    assert q.transfer.tau_s_bounds == (1.0, 18.0)
    with pytest.raises(ProblemError) as e:      # a given bound stays, and is checked
        q.with_overrides(["definition.departure.tau_max=10.0"])
    assert str(e.value).startswith("definition.tau_s_bounds: must lie in [0, tau_max = 10.0]")


# ----------------------------------------------------------------------------- derived_values

def test_derived_values_lists_the_bounds_left_out_with_their_values():
    T1, T2 = _reference_period("L1", 8000.0), _reference_period("L2", 8000.0)
    assert derived_values(_definition(L1L2)) == {"tau_h1_bounds": [0.0, T1],
                                                 "tau_h2_bounds": [0.0, T2]}
    assert derived_values(_definition(CIRC)) == {"tau_h_bounds": [0.0, T1]}
    assert derived_values(_definition(GTO)) == {"tau_s_bounds": [0.0, 18.39],
                                                "tau_h_bounds": [0.0, T1]}
    d = _definition(L1L2)
    d.update(tau_h1_bounds=[0.1, 0.2], tau_h2_bounds=None)      # null: derived too
    assert derived_values(d) == {"tau_h2_bounds": [0.0, T2]}
    with pytest.raises(FieldError):
        derived_values(dict(d, tof_days=[5.0]))


def test_optional_keys_include_the_derivable_bounds_so_they_can_be_overridden():
    T1 = _reference_period("L1", 8000.0)
    assert optional_definition_keys(_definition(CIRC)) == {"dv0_bounds_km_s": [0.0, 0.0],
                                                           "tau_h_bounds": [0.0, T1]}
    assert set(optional_definition_keys(_definition(GTO))) == {
        "dv0_bounds_km_s", "dv0_in_chi", "omega_in_chi", "omega_bounds", "tau_s_bounds",
        "tau_h_bounds"}
    p = catalogue.builtin(CIRC).with_overrides(["definition.tau_h_bounds=0.3,0.4"])
    assert p.transfer.tau_h_bounds == (0.3, 0.4) and p.definition["tau_h_bounds"] == [0.3, 0.4]
    with pytest.raises(ProblemError, match=r"^definition\.tau_h_bounds: lower 0.4"):
        catalogue.builtin(CIRC).with_overrides(["definition.tau_h_bounds=0.4,0.3"])
    # a key that is neither optional nor given is still refused by the overrides
    with pytest.raises(ProblemError, match="unknown field"):
        catalogue.builtin(CIRC).with_overrides(["definition.tau_h1_bounds=0.3,0.4"])


def test_definitions_keep_what_was_given_and_the_record_shows_both():
    for name in (L1L2, CIRC, GTO):
        d = _definition(name)
        tp = from_definition(d)
        assert to_definition(tp) == d                        # given fields only
        assert set(tp.derived) == set(derived_values(d)) and not set(tp.derived) & set(d)
        n = len(tp.chi_names)
        chi = 0.5 * (tp.lower() + tp.upper())
        res = SimpleNamespace(z=np.zeros(7), m_f=0.99, switch_times=[], residual_norm=0.0,
                              law="bang_bang", initial_throttle=1.0)
        rec = store.build_record(tp, chi, res)
        assert list(rec)[:2] == ["problem", "derived"] and len(rec["chi"]) == n
        assert rec["derived"] == derived_values(d)
        for k, v in rec["derived"].items():                   # "problem": every bound
            assert rec["problem"][k] == v


# ------------------------------------------------------------------------------------ refusals

def _edit(d, path, value):
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return d


@pytest.mark.parametrize("case, edit, value, path, text", [
    (L1L2, ("bogus",), 1.0, ("bogus",), "unknown field"),
    (L1L2, ("departure", "az_kms"), 8000.0, ("departure", "az_kms"), "unknown field"),
    (L1L2, ("spacecraft", "mass"), 1.0, ("spacecraft", "mass"), "unknown field"),
    (L1L2, ("tau_h1_bounds",), [0.0, float("nan")], ("tau_h1_bounds", 1), "must be finite"),
    (L1L2, ("tof_days",), [5.0, float("inf")], ("tof_days", 1), "must be finite"),
    (L1L2, ("tau_h2_bounds",), [2.0, 1.0], ("tau_h2_bounds",), "lower 2.0 must be < upper"),
    (L1L2, ("tof_days",), [35.0, 5.0], ("tof_days",), "lower 35.0 must be < upper"),
    (L1L2, ("tof_days",), [0.0, 5.0], ("tof_days", 0), "greater than 0"),
    (L1L2, ("departure", "libration_point"), "L3", ("departure", "libration_point"),
     "unknown libration point 'L3'"),
    (L1L2, ("arrival", "branch"), "up", ("arrival", "branch"), "'north' or 'south'"),
    (L1L2, ("arrival", "az_km"), 40000.0, ("arrival", "az_km"), "no L2 halo of A_z = 40000.0"),
    (L1L2, ("departure", "az_km"), 400000.0, ("departure", "az_km"), "no L1 halo"),
    (L1L2, ("departure", "az_km"), -5.0, ("departure", "az_km"), "greater than 0"),
    (L1L2, ("spacecraft", "m0_kg"), True, ("spacecraft", "m0_kg"), "valid number"),
    (L1L2, ("departure", "az_km"), True, ("departure", "az_km"), "valid number"),
    (L1L2, ("tau_h1_bounds",), [False, 1.0], ("tau_h1_bounds", 0), "valid number"),
    (L1L2, ("tof_days",), "5,35", ("tof_days",), "valid tuple"),
    (L1L2, ("type",), "spiral", ("type",), "unknown 'spiral'"),
    (CIRC, ("r0_km",), 5000.0, ("r0_km",), "inside the Earth"),
    (CIRC, ("dv0_bounds_km_s",), [0.0, 9.0], ("dv0_bounds_km_s", 1), "less than or equal to 5"),
    (CIRC, ("tau_h1_bounds",), [0.0, 1.0], ("tau_h1_bounds",), "unknown field"),
    (GTO, ("departure", "perigee_altitude_km"), False, ("departure", "perigee_altitude_km"),
     "valid number"),
    (GTO, ("departure", "apogee_radius_km"), 6500.0, ("departure", "apogee_radius_km"),
     "below the perigee radius"),
    (GTO, ("departure", "omega"), 7.0, ("departure", "omega"), "less than or equal to"),
    (GTO, ("departure", "tau_max"), 400.0, ("departure", "tau_max"), "burn the whole mass"),
    (GTO, ("departure", "dv0_kick"), [0.05, 0.0, 0.0], ("departure", "dv0_kick"),
     "needs the kick switched on"),
    (GTO, ("tau_s_bounds",), [0.0, 30.0], ("tau_s_bounds",), "must lie in [0, tau_max"),
    (GTO, ("segments",), 1.5, ("segments",), "valid integer"),
    (GTO, ("dv0_in_chi",), 1, ("dv0_in_chi",), "valid boolean"),
])
def test_refusals_name_the_field_by_path(case, edit, value, path, text):
    d = _edit(_definition(case), edit, value)
    dotted = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in path).lstrip(".")
    with pytest.raises(FieldError) as e:
        from_definition(d)
    assert e.value.path == path and str(e.value).startswith(f"{dotted}: "), str(e.value)
    assert text in str(e.value), str(e.value)
    # through the problem loader: the same field under "definition"
    p = catalogue.builtin(case).to_dict()
    p["definition"] = d
    with pytest.raises(FieldError) as e:
        cr3bp_from_dict(p)
    assert e.value.path == ("definition",) + path
    assert str(e.value).startswith(f"definition.{dotted}: "), str(e.value)


def test_a_given_kick_outside_its_bounds_is_named_by_its_index():
    d = _definition(GTO)
    d["dv0_bounds_km_s"] = [0.0, 0.1]
    d["departure"]["dv0_kick"] = [0.2, 0.0, 0.0]
    with pytest.raises(FieldError) as e:
        from_definition(d)
    assert e.value.path == ("departure", "dv0_kick", 0)
    assert str(e.value).startswith("departure.dv0_kick[0]: 0.2 km/s outside dv0_bounds_km_s")


# ------------------------------------------------------------------------------------ the schema

def test_the_schema_describes_every_field_and_reads_every_built_in_definition():
    s = TypeAdapter(DEFINITION).json_schema()
    assert set(s["discriminator"]["mapping"]) == {"halo_to_halo", "circular_to_halo",
                                                  "gto_to_halo"}
    for name, sec in s["$defs"].items():
        assert sec.get("description") and sec.get("additionalProperties") is False, name
        for field, prop in sec["properties"].items():
            assert prop.get("description"), (name, field)
    props = s["$defs"]["GtoDeparture"]["properties"]
    assert props["energy"]["enum"] == ["kepler", "jacobi"]
    assert props["omega"]["anyOf"][0]["maximum"] == pytest.approx(2 * math.pi)
    assert s["$defs"]["Halo"]["properties"]["libration_point"]["enum"] == ["L1", "L2"]
    assert s["$defs"]["Halo"]["properties"]["branch"]["enum"] == ["north", "south"]
    assert set(s["$defs"]["Spacecraft"]["properties"]) == {"m0_kg", "thrust_n", "isp_s",
                                                                "g0_m_s2"}
    ta = TypeAdapter(DEFINITION)
    for p in catalogue.builtin_all():
        if p.dynamics == "cr3bp":
            assert ta.validate_python(p.definition).type == p.definition["type"]
