"""Issue 2: the project's own interfaces, exchanged between two processes over DDS."""
import math

import pytest
import rclpy

from orbit_opt import catalogue
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S
from orbit_opt_msgs.action import SolveTransfer
from orbit_opt_nodes import convert

import rosutil


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    log = tmp_path_factory.mktemp("ps") / "problem_server.log"
    server = rosutil.start_node("problem_server", log_path=str(log))
    rclpy.init()
    node = rclpy.create_node("test_interfaces_client")
    yield node
    node.destroy_node()
    rclpy.shutdown()
    assert rosutil.stop(server) == 0, log.read_text()


def test_generated_types_have_the_designed_fields():
    for cls, names in [
        (M.TransferProblem, ["name", "initial_orbit", "final_orbit", "constrained_final",
                             "spacecraft", "bounds", "cost_variant", "de", "refinement"]),
        (M.TransferResult, ["run_id", "status", "error", "tf_s", "x7f", "j_mod", "residuals",
                            "h_f", "powered_arcs", "parameters", "trajectory", "evaluations",
                            "wall_time_s"]),
        (M.Convergence, ["run_id", "generation", "evaluations", "best_j_mod", "median_j_mod",
                         "best_parameters", "elapsed_s", "evaluations_per_s"]),
        (M.Trajectory, ["t_s", "states", "switching_function", "alpha_rad", "beta_rad",
                        "throttle", "arcs"]),
        (M.EvaluationBatch, ["run_id", "generation", "indices", "parameters"]),
        (M.EvaluationResults, ["run_id", "generation", "indices", "j_mod", "residuals", "status"]),
    ]:
        fields = cls.get_fields_and_field_types()
        for n in names:
            assert n in fields, (cls.__name__, n)
    for srv in (S.DefineProblem, S.ListProblems, S.RequestTransfer, S.GetResult, S.CancelRun,
                S.EvaluateBatch, S.Refine):
        assert srv.Request and srv.Response
    assert SolveTransfer.Goal and SolveTransfer.Feedback and SolveTransfer.Result


def test_define_problem_roundtrip_over_dds(graph):
    node = graph
    p = catalogue.builtin("paper000-global")
    m = convert.problem_to_msg(p)
    m.name = "user-global-variant"
    m.spacecraft.max_thrust_n = 750.0
    m.bounds.upper[7] = 35000.0
    cli = node.create_client(S.DefineProblem, "/orbit_opt/define_problem")
    resp = rosutil.call(node, cli, S.DefineProblem.Request(problem=m))
    assert resp.ok, resp.error
    assert resp.name == "user-global-variant"

    lst = node.create_client(S.ListProblems, "/orbit_opt/list_problems")
    out = rosutil.call(node, lst, S.ListProblems.Request())
    assert set(catalogue.builtin_names()) <= set(out.names)
    got = {q.name: q for q in out.problems}["user-global-variant"]
    assert got.spacecraft.max_thrust_n == 750.0
    assert got.spacecraft.initial_mass_kg == 3000.0
    assert got.initial_orbit.a_km == pytest.approx(6571.004)
    assert got.final_orbit.i_deg == 65.0
    assert list(got.bounds.names) == list(m.bounds.names)
    assert got.bounds.upper[7] == 35000.0
    assert got.bounds.lower[6] == pytest.approx(-math.pi)
    assert list(got.constrained_final) == [True] * 5 + [False]
    assert got.de.population == 100 and got.de.f == pytest.approx(0.8)
    back = convert.problem_from_msg(got)
    assert back.spacecraft.max_thrust_n == 750.0 and back.bounds["tf_s"] == [20000.0, 35000.0]


@pytest.mark.parametrize("mutate, expect", [
    (lambda m: setattr(m.initial_orbit, "e", 1.2), "initial_orbit.e"),
    (lambda m: setattr(m.spacecraft, "max_thrust_n", -1.0), "spacecraft.max_thrust_n"),
    (lambda m: setattr(m.spacecraft, "exhaust_velocity_m_s", float("nan")),
     "spacecraft.exhaust_velocity_m_s"),
    (lambda m: m.bounds.lower.__setitem__(7, 50000.0), "bounds.tf_s"),
    (lambda m: setattr(m, "cost_variant", "nope"), "cost_variant"),
    (lambda m: setattr(m, "name", ""), "name"),
])
def test_define_problem_rejects_bad_input_and_keeps_serving(graph, mutate, expect):
    node = graph
    m = convert.problem_to_msg(catalogue.builtin("paper000-global"))
    m.name = "bad-one"
    mutate(m)
    cli = node.create_client(S.DefineProblem, "/orbit_opt/define_problem")
    resp = rosutil.call(node, cli, S.DefineProblem.Request(problem=m))
    assert not resp.ok
    assert expect in resp.error
    # still serving
    lst = node.create_client(S.ListProblems, "/orbit_opt/list_problems")
    assert "paper000-global" in rosutil.call(node, lst, S.ListProblems.Request()).names
