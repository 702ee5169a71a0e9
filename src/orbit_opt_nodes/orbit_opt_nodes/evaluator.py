"""evaluator: serves evaluate_batch for the DE manager; one per core, any host in the domain.

Each evaluator has its own service, /orbit_opt/evaluators/<node name>/evaluate_batch, so the
manager can address and re-dispatch batches per evaluator; joining and leaving is seen in
the ROS graph. Compiled dynamics are cached per problem (and on disk across processes).
"""
from __future__ import annotations

import sys
import time

import numpy as np
from rclpy.node import Node

from orbit_opt.cost import TransferEvaluator
from orbit_opt.problems import PARAMETER_NAMES, ProblemError
from orbit_opt_msgs import msg as M
from orbit_opt_msgs import srv as S

from . import common, convert
from .refining import ProblemCache, RefinerCache

MAX_ROWS = 100_000
CACHE_SIZE = 8


class Evaluator(Node):
    def __init__(self):
        super().__init__("evaluator")
        self.evaluators = ProblemCache(TransferEvaluator, size=CACHE_SIZE)
        self.delay_s = float(self.declare_parameter("delay_s", 0.0).value)  # for fault tests
        self.srv = self.create_service(S.EvaluateBatch, common.evaluator_service(self.get_name()),
                                       self.on_batch)
        # candidate polishing is spread over the evaluators as well (the refiner node does the
        # final polish and publishes the trajectory)
        self.refiners = RefinerCache(size=2)
        self.create_service(S.Refine, common.evaluator_service(self.get_name(), common.REFINE_SERVICE),
                            self.on_refine)
        self.get_logger().info(f"serving {common.evaluator_service(self.get_name())}")

    @common.guarded("evaluation failed")
    def on_batch(self, req, resp):
        b = req.batch
        t0 = time.time()
        n = int(b.n_params)
        if n != len(PARAMETER_NAMES):
            raise ProblemError(f"batch.n_params: expected {len(PARAMETER_NAMES)}, got {n}")
        if len(b.parameters) != n * len(b.indices):
            raise ProblemError("batch.parameters: length must be n_params * len(indices)")
        if len(b.indices) > MAX_ROWS:
            raise ProblemError(f"batch: at most {MAX_ROWS} rows")
        ev = self.evaluators.get(req.problem)
        rows = np.asarray(b.parameters, float).reshape(len(b.indices), n)
        J, R, St = ev.batch(rows)
        if self.delay_s:
            time.sleep(self.delay_s)
        resp.ok = True
        resp.results = M.EvaluationResults(
            run_id=b.run_id, generation=b.generation, batch_id=b.batch_id,
            evaluator=self.get_name(), indices=list(b.indices), j_mod=convert.as_float_list(J),
            n_residuals=R.shape[1], residuals=convert.as_float_list(np.nan_to_num(R, nan=1e300)),
            status=[int(s) for s in St], compute_s=time.time() - t0)
        return resp


    @common.guarded("refinement failed")
    def on_refine(self, req, resp):
        t0 = time.time()
        ref, r = self.refiners.refine(req)
        resp.ok = True
        resp.result = convert.evaluation_to_result(
            r.evaluation, r.chi, ref.ev.residual_names, run_id=req.run_id, problem=ref.problem.name,
            status=0 if r.evaluation.status == 0 else 1,
            evaluations=sum(n for _, _, n in r.stages), wall_time_s=time.time() - t0)
        return resp


def main(args=None):
    common.spin_node(Evaluator, args=args if args is not None else sys.argv)


if __name__ == "__main__":
    main()
