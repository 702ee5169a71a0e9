"""Issue 23: the problem files in examples/ through real processes, the way the README gives
them: `orbit-opt define FILE`, `orbit-opt request FILE --set ... --json` (short settings),
the status and the record's independent verification, `orbit-opt export RUN.mcap --format oem`
read back by the test's own OEM parser; bad files refused with the field and the line while
the server keeps serving; the file content through the service itself, as
`ros2 service call /orbit_opt/define_problem` sends it.
"""
import json
import os
import subprocess

import numpy as np
import pytest
import rosutil
import yaml
from export_reference import read_oem, reference
from spk_kernel import write_two_body_kernel

from orbit_opt import registry, schema
from orbit_opt.constants import AU_KM
from orbit_opt.views import export
from orbit_opt_msgs import srv as S
from orbit_opt_nodes import export_cmd

EXAMPLES = os.path.join(rosutil.ROOT, "examples")
CLI = os.path.join(rosutil.LIBEXEC, "orbit-opt")

# Short settings per example where they are also quicker: a small DE and one candidate on
# the two-body examples (the flyby chain: 33 s instead of 133 s with its file's DE and a
# 5-iteration NLP), a short NLP on the halo. What is tested is the path from the file to a
# verified export, not the optimum (docs/results has those).
SHORT = {
    "leo-plane-change.yaml": [],
    "earth-asteroid.yaml": ["search.population=8", "search.generations=2",
                            "search.candidates=1"],
    "earth-flyby-chain.yaml": ["search.population=8", "search.generations=2",
                               "search.candidates=1", "search.nlp_iterations=5"],
    "halo-l2-to-l1.yaml": ["search.nlp_rounds=2"],
}


def orbit_opt(*args, timeout=900):
    """Run the installed CLI on the test's ROS domain: (exit code, stdout, stderr)."""
    p = subprocess.run([CLI, *args], env=rosutil.ros_env(), capture_output=True, text=True,
                       timeout=timeout, cwd=rosutil.ROOT)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("examples")
    g = rosutil.Graph.pipeline(tmp, "batch_timeout_s:=60.0", runs_dir=tmp / "runs")
    yield g
    g.close()


def test_every_example_is_a_valid_problem_file():
    names = sorted(f for f in os.listdir(EXAMPLES) if f.endswith(".yaml"))
    assert set(SHORT) <= set(names)
    for name in names:
        p = registry.load_problem_file(os.path.join(EXAMPLES, name))
        assert p.name == name[:-len(".yaml")]


@pytest.mark.parametrize("example", sorted(SHORT))
def test_example_solves_verifies_and_exports(graph, example, tmp_path):
    path = os.path.join("examples", example)
    code, out, err = orbit_opt("define", path)
    assert code == 0, err
    assert out.strip() == example[:-len(".yaml")]
    sets = [a for kv in SHORT[example] for a in ("--set", kv)]
    code, out, err = orbit_opt("request", path, *sets, "--json")
    assert code == 0, err
    d = json.loads(out.strip().splitlines()[-1])
    assert d["status"] == "success", d.get("error")
    assert d["problem"] == example[:-len(".yaml")]
    assert rosutil.wait_until(lambda: rosutil.mcap_closed(d["log_file"]), 30)
    oem = tmp_path / "out.oem"
    code, out, err = orbit_opt("export", d["log_file"], "--format", "oem", "--out", str(oem))
    assert code == 0, err
    # the independent check: every OEM state against the test's own re-propagation of the
    # logged result (scipy DOP853 on equations typed in tests/support), read back by `oem`
    rec, problem, _ = export_cmd.read_mcap(d["log_file"])
    ref = reference(rec, problem=problem)
    _, segs = read_oem(oem)
    assert len(segs) >= 2
    t_dep = segs[0][1][0]
    for meta, ep, r, v in segs:
        assert meta["OBJECT_NAME"] == d["problem"] and meta["TIME_SYSTEM"] == "TDB"
        t = (ep - t_dep).sec
        rr, vr, _ = ref.state(ref.leg_of(0.5 * (t[0] + t[-1])), t)
        assert np.max(np.abs(r - rr)) < 1e-4 and np.max(np.abs(v - vr)) < 1e-7
    if export.dynamics_of(rec) != "mee":
        assert rec["m_f_kg"] == d["m_f_kg"] > 0
    if example == "halo-l2-to-l1.yaml":
        # the file leaves the phase bounds out: each is one period of its own halo, and the
        # record shows them as derived
        assert d["derived"]["tau_h1_bounds"] == [0.0, d["departure"]["halo_period"]]
        assert d["derived"]["tau_h2_bounds"] == [0.0, d["arrival"]["halo_period"]]


def test_a_body_from_an_spk_kernel_solves_like_the_same_elements(graph, tmp_path):
    """examples/earth-asteroid.yaml with its asteroid given instead by an SPK kernel (made by
    SPICE alone from the same elements, next to the file, named by a relative path): the
    same transfer to well below the kernel's own interpolation error."""
    text = open(os.path.join(EXAMPLES, "earth-asteroid.yaml")).read()
    doc, _ = schema.parse_text(text, "yaml")
    el = dict(doc["definition"]["bodies"].pop("my-asteroid")["elements"])
    el["a_km"] = el.pop("a_au") * AU_KM
    write_two_body_kernel(str(tmp_path / "asteroid.bsp"), 2900042, el, half_span_days=1500.0)
    doc["name"] = "earth-asteroid-spk"
    doc["definition"]["bodies"]["my-asteroid-spk"] = {
        "spk": {"path": "asteroid.bsp", "naif_id": 2900042}}
    doc["definition"]["nodes"][1]["body"] = "my-asteroid-spk"
    path = tmp_path / "earth-asteroid-spk.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    sets = [a for kv in SHORT["earth-asteroid.yaml"] for a in ("--set", kv)]
    results = []
    for f in (os.path.join("examples", "earth-asteroid.yaml"), str(path)):
        code, out, err = orbit_opt("request", f, *sets, "--json")
        assert code == 0, err
        results.append(json.loads(out.strip().splitlines()[-1]))
    by_elements, by_kernel = results
    assert by_kernel["status"] == by_elements["status"] == "success"
    assert by_kernel["bodies"]["my-asteroid-spk"]["spk"]["path"] == str(tmp_path / "asteroid.bsp")
    assert abs(by_kernel["m_f_kg"] - by_elements["m_f_kg"]) < 1e-3
    for k, v in by_elements["parameters"].items():
        assert abs(by_kernel["parameters"][k] - v) < 1e-3, k


def test_file_content_through_the_service_as_ros2_service_call_sends_it(graph):
    """The README's copy-pasteable route: the file's text as a JSON string inside the
    request's YAML, parsed the way `ros2 service call` parses its argument."""
    text = open(os.path.join(EXAMPLES, "halo-l2-to-l1.yaml")).read().replace(
        "name: halo-l2-to-l1", "name: halo-via-ros2")
    arg = json.dumps({"problem_file": text})
    # ros2 service call reads its argument with yaml.safe_load and copies each field into
    # the request (rosidl_runtime_py.set_message_fields, not in the PyPI wheels)
    req = S.DefineProblem.Request(**yaml.safe_load(arg))
    r = graph.call(S.DefineProblem, "/orbit_opt/define_problem", req)
    assert r.ok and r.name == "halo-via-ros2", r.error
    names = graph.call(S.ListProblems, "/orbit_opt/list_problems", S.ListProblems.Request()).names
    assert "halo-via-ros2" in names


@pytest.mark.parametrize("edit, field, line", [
    (("de:\n  population: 16", "de:\n  populaton: 16"), "de.populaton: unknown field", 5),
    (("a_km: 7000.0", "a_km: -7000.0"), "initial_orbit.a_km", 2),
    (("tf_s: [5000.0, 20000.0]", "tf_s: [20000.0, 5000.0]"), "bounds.tf_s", 5),
    (("i_deg: 28.5", "i_deg: .nan"), "initial_orbit.i_deg", 2),
    (("a_km: 9000.0", "a_km: 9000 km"), "final_orbit.a_km: Input should be a valid number", 3),
])
def test_bad_files_are_refused_naming_field_and_line(graph, tmp_path, edit, field, line):
    text = ("name: bad-file\ninitial_orbit: {a_km: 7000.0, e: 0.0, i_deg: 28.5, raan_deg: 0.0}\n"
            "final_orbit: {a_km: 9000.0, e: 0.0, i_deg: 33.0, raan_deg: 0.0}\n"
            "de:\n  population: 16\n"
            "spacecraft: {max_thrust_n: 1000.0, initial_mass_kg: 3000.0, "
            "exhaust_velocity_m_s: 3922.6}\n")
    bounds = {"lambda1_0": [-1.0, 1.0], "lambda2_0": [-1.0, 1.0], "lambda3_0": [-1.0, 1.0],
              "lambda4_0": [-1.0, 1.0], "lambda5_0": [-1.0, 1.0], "lambda7_0": [-10.0, 10.0],
              "x6_0_rad": [-3.0, 3.0]}
    text += "bounds:\n" + "".join(f"  {k}: {v}\n" for k, v in bounds.items()) + \
        "  tf_s: [5000.0, 20000.0]\n"
    old, new = edit
    assert old in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace(old, new))
    (tmp_path / "good.yaml").write_text(text)
    code, out, err = orbit_opt("define", str(bad))
    assert code != 0 and field in err, err
    if field.startswith("bounds.tf_s"):
        line = text.splitlines().index("  tf_s: [5000.0, 20000.0]") + 1
    assert f"(line {line})" in err, err
    # the same content through the service itself is refused the same way, and the server
    # keeps serving: the good file is defined right after
    r = graph.call(S.DefineProblem, "/orbit_opt/define_problem",
                   S.DefineProblem.Request(problem_file=bad.read_text()))
    assert not r.ok and field in r.error and f"(line {line})" in r.error
    code, out, err = orbit_opt("define", str(tmp_path / "good.yaml"))
    assert code == 0 and out.strip() == "bad-file", err


def test_unknown_body_is_refused_with_its_line(graph, tmp_path):
    text = open(os.path.join(EXAMPLES, "earth-asteroid.yaml")).read()
    bad = text.replace("body: earth", "body: vulcan", 1)
    assert bad != text
    r = graph.call(S.DefineProblem, "/orbit_opt/define_problem",
                   S.DefineProblem.Request(problem_file=bad))
    line = bad.splitlines().index(next(ln for ln in bad.splitlines() if "vulcan" in ln)) + 1
    assert not r.ok and "definition.nodes[0].body" in r.error and f"(line {line})" in r.error, \
        r.error
    r = graph.call(S.ListProblems, "/orbit_opt/list_problems", S.ListProblems.Request())
    assert "paper001-earth-mars" in r.names


@pytest.mark.parametrize("spk, field", [
    ({"path": "/nonexistent/kernel.bsp", "naif_id": 2900043}, "spk.path"),
    ({"path": "examples/earth-asteroid.yaml", "naif_id": 2900043}, "spk.path"),
    ({"naif_id": 2900043}, "spk.path: missing field"),
])
def test_bad_kernels_are_refused_and_the_server_keeps_serving(graph, spk, field):
    doc, _ = schema.parse_text(open(os.path.join(EXAMPLES, "earth-asteroid.yaml")).read(),
                               "yaml")
    doc["name"] = "bad-kernel"
    doc["definition"]["bodies"] = {"kernel-body": {"spk": spk}}
    doc["definition"]["nodes"][1]["body"] = "kernel-body"
    r = graph.call(S.DefineProblem, "/orbit_opt/define_problem",
                   S.DefineProblem.Request(problem_file=json.dumps(doc)))
    assert not r.ok and f"definition.bodies.kernel-body.{field}" in r.error, r.error
    r = graph.call(S.DefineProblem, "/orbit_opt/define_problem", S.DefineProblem.Request(
        problem_file=open(os.path.join(EXAMPLES, "halo-l2-to-l1.yaml")).read(),
        validate_only=True))
    assert r.ok, r.error
