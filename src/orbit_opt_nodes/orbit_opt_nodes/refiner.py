"""refiner: serves /orbit_opt/refine (Nelder-Mead + shooting polish from the core) and
publishes each refined trajectory on /orbit_opt/trajectory (latched)."""
from __future__ import annotations

import time

from rclpy.node import Node

from orbit_opt.trajectory import sample
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S

from . import common, convert
from .refining import RefinerCache


class RefinerNode(Node):
    def __init__(self):
        super().__init__("refiner")
        self.cache = RefinerCache(size=4)
        self.pub = self.create_publisher(M.Trajectory, f"{common.NS}/trajectory", common.LATCHED)
        self.create_service(S.Refine, f"{common.NS}/refine", self.on_refine)
        self.get_logger().info("ready")

    @common.guarded("refinement failed")
    def on_refine(self, req, resp):
        t0 = time.time()
        refiner, r = self.cache.refine(req)
        p = refiner.problem
        traj = convert.trajectory_to_msg(sample(refiner.ev, r.chi), req.run_id, p.name,
                                         convert.stamp_now(self))
        self.pub.publish(traj)
        resp.ok = True
        resp.result = convert.evaluation_to_result(
            r.evaluation, r.chi, refiner.ev.residual_names, run_id=req.run_id, problem=p.name,
            status=0 if r.evaluation.status == 0 else 1, trajectory=traj,
            evaluations=sum(n for _, _, n in r.stages), wall_time_s=time.time() - t0,
            stamp=convert.stamp_now(self))
        return resp


def main(args=None):
    common.spin_node(RefinerNode, args=args)


if __name__ == "__main__":
    main()
