"""refiner: serves /orbit_opt/refine (Nelder-Mead + shooting polish from the core) and
publishes each refined trajectory on /orbit_opt/trajectory (latched)."""
from __future__ import annotations

import time

from rclpy.node import Node

from orbit_opt import registry
from orbit_opt.equinoctial.work import final_evaluator
from orbit_opt.equinoctial.trajectory import sample
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S

from . import common, convert


class RefinerNode(Node):
    def __init__(self):
        super().__init__("refiner")
        self.pub = self.create_publisher(M.Trajectory, f"{common.NS}/trajectory", common.LATCHED)
        self.create_service(S.Refine, f"{common.NS}/refine", self.on_refine)
        self.get_logger().info("ready")

    @common.guarded("refinement failed")
    def on_refine(self, req, resp):
        t0 = time.time()
        p = convert.problem_from_msg(req.problem)
        r = registry.job(req.job or "polish", p, req.parameters)
        traj = None
        if r.chi is not None and r.evaluation is not None:
            traj = convert.trajectory_to_msg(sample(final_evaluator(p), r.chi), req.run_id,
                                             p.name, convert.stamp_now(self))
            self.pub.publish(traj)
        convert.fill_job_response(resp, r, run_id=req.run_id, problem=p.name,
                                  wall_time_s=time.time() - t0)
        if traj is not None:
            resp.result.trajectory = traj
        resp.result.stamp = convert.stamp_now(self)
        return resp


def main(args=None):
    common.spin_node(RefinerNode, args=args)


if __name__ == "__main__":
    main()
