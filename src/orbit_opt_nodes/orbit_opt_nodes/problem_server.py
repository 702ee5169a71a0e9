"""problem_server: the problem catalogue (built-in paper cases + user-defined)."""
from __future__ import annotations

from rclpy.node import Node

from orbit_opt import catalogue, registry

from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S

from . import common, convert

MAX_USER_PROBLEMS = 1000


class ProblemServer(Node):
    def __init__(self):
        super().__init__("problem_server")
        self.problems = {p.name: p for p in catalogue.builtin_all()}
        self.builtin = set(self.problems)
        self.pub = self.create_publisher(M.ProblemCatalog, f"{common.NS}/problems",
                                         common.CATALOGUE)
        self.create_service(S.DefineProblem, f"{common.NS}/define_problem", self.on_define)
        self.create_service(S.ListProblems, f"{common.NS}/list_problems", self.on_list)
        self.publish_catalog()
        self.get_logger().info(f"serving {len(self.problems)} problems")

    def publish_catalog(self):
        self.pub.publish(M.ProblemCatalog(
            problems=[convert.problem_to_msg(p) for p in self.problems.values()]))

    @common.guarded("invalid problem")
    def on_define(self, req, resp):
        if req.problem_file.strip():
            p = registry.problem_from_text(req.problem_file)
        else:
            p = convert.problem_from_msg(req.problem)
        resp.name = p.name
        if req.validate_only:
            resp.ok = True
            return resp
        if p.name in self.builtin:
            resp.ok, resp.error = False, f"name: {p.name!r} is a built-in problem; choose another"
            return resp
        if p.name not in self.problems and len(self.problems) - len(self.builtin) >= MAX_USER_PROBLEMS:
            resp.ok, resp.error = False, f"catalogue full ({MAX_USER_PROBLEMS} user problems)"
            return resp
        self.problems[p.name] = p
        self.publish_catalog()
        resp.ok = True
        return resp

    def on_list(self, req, resp):
        resp.names = list(self.problems)
        resp.problems = [convert.problem_to_msg(p) for p in self.problems.values()]
        return resp


def main(args=None):
    common.spin_node(ProblemServer, args=args)


if __name__ == "__main__":
    main()
