"""Problem files (issue 23): every built-in problem round-trips through the editable YAML that
`orbit-opt problems --show` prints, errors name the field and its line, YAML 1.2 numbers,
derived bounds shown and re-derived, and docs/problem-files.md is the schema's own page."""
import os

import pytest
from paths import ROOT

from orbit_opt import catalogue, registry, schema
from orbit_opt.errors import ProblemError
from orbit_opt.views import problem_reference


@pytest.mark.parametrize("name", catalogue.builtin_names())
def test_every_builtin_round_trips_through_its_problem_file(name):
    p = catalogue.builtin(name)
    text = schema.to_yaml(registry.problem_document(p), header=f"{name}\nas shown")
    assert text.startswith(f"# {name}\n# as shown\ndynamics: {registry.dynamics_of(p)}\n")
    assert registry.problem_from_text(text).to_json() == p.to_json()


def test_the_reference_page_is_the_schema_s_own():
    with open(os.path.join(ROOT, "docs", "problem-files.md")) as fh:
        assert fh.read() == problem_reference.page(), \
            "regenerate: python -m orbit_opt.views.problem_reference > docs/problem-files.md"


def test_every_field_of_every_dynamics_is_on_the_page():
    page = problem_reference.page()
    for dyn in registry.LOADERS:
        for p in (x for x in catalogue.builtin_all() if registry.dynamics_of(x) == dyn):
            for key in _paths(registry.problem_document(p)):
                assert f"`{key}`" in page, (dyn, key)


def _paths(d, prefix=""):
    for k, v in d.items():
        path = f"{prefix}.{k}" if prefix else k
        yield path
        if isinstance(v, dict) and k != "bounds":
            yield from _paths(v, path)
        if isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                yield from _paths(item, f"{path}[]")


@pytest.mark.parametrize("old, new, field", [
    ("az_km: 10000.0", "az_km: -1.0", "definition.departure.az_km"),
    ("tof_days: [5.0, 35.0]", "tof_days: [35.0, 5.0]", "definition.tof_days"),
    ("tof_days: [5.0, 35.0]", "tof_days: [5.0, .nan]", "definition.tof_days"),
    ("type: halo_to_halo", "type: halo_to_spiral", "definition.type"),
    ("{m0_kg: 1000.0", "{m0_kg: true", "definition.spacecraft.m0_kg"),
    ("description:", "descripton:", "descripton: unknown field"),
])
def test_errors_name_the_field_and_its_line(old, new, field):
    with open(os.path.join(ROOT, "examples", "halo-l2-to-l1.yaml")) as fh:
        text = fh.read()
    assert old in text
    bad = text.replace(old, new, 1)
    line = next(k for k, ln in enumerate(bad.splitlines(), 1) if new in ln)
    with pytest.raises(ProblemError) as exc:
        registry.problem_from_text(bad)
    assert str(exc.value).startswith(field) and str(exc.value).endswith(f"(line {line})"), \
        str(exc.value)


def test_unparsable_text_names_its_line():
    with pytest.raises(ProblemError, match=r"invalid YAML at line \d+, column \d+"):
        registry.problem_from_text("name: x\ndefinition: [1, 2\n")
    with pytest.raises(ProblemError, match=r"invalid JSON at line 1"):
        registry.problem_from_text("{name: x}", fmt="json")


def test_numbers_are_read_as_yaml_1_2_reads_them():
    data, _ = schema.parse_text("a: 1.32712440018e11\nb: 1e5\nc: -2.5E-3\nd: 7\ne: text", "yaml")
    assert data == {"a": 1.32712440018e11, "b": 1e5, "c": -2.5e-3, "d": 7, "e": "text"}


def test_derived_bounds_are_shown_and_follow_an_override():
    p = catalogue.builtin("paper001-l1halo-l2halo")
    derived = registry.derived_values(p)
    assert set(derived) == {"tau_h1_bounds", "tau_h2_bounds"}
    assert "tau_h1_bounds" not in registry.problem_document(p)["definition"]
    q = p.with_overrides(["definition.departure.libration_point=L2"])
    assert registry.derived_values(q)["tau_h1_bounds"] == derived["tau_h2_bounds"]  # same halo
    assert registry.derived_values(catalogue.builtin("paper000-global")) == {}
