"""TransferEvaluator.batch(rows) through the SIMD batch propagator
(propagation.equinoctial_batch): the same J_mod, residuals and status as the scalar loop."""
from __future__ import annotations

import numpy as np

from orbit_opt.equinoctial.problem import PARAMETER_NAMES
from orbit_opt.propagation.equinoctial_batch import MEEBatchPropagator
from orbit_opt.propagation.status import Status


class BatchEvaluator:
    """TransferEvaluator.batch(rows) through MEEBatchPropagator: same (J_mod, residuals, status).

    Mirrors TransferEvaluator.evaluate row by row (input checks, initial state, penalties,
    residual formula of residuals_at), with the propagation done SIMD-wide and H_f from one
    vectorised diagnostics cfunc call at each row's final throttle.
    """

    def __init__(self, ev, batch_size: int | None = None, stop_event: bool = True):
        self.ev = ev
        self.bprop = MEEBatchPropagator(ev.problem.u_max, ev.problem.c, ev.tol, ev.prop.guards,
                                        batch_size=batch_size, stop_event=stop_event)

    def propagate_rows(self, rows):
        """(valid mask, [PropagationResult or None]) for rows (n, 8)."""
        ev = self.ev
        rows = np.atleast_2d(np.asarray(rows, float))
        n = len(rows)
        ok = (np.all(np.isfinite(rows), axis=1) if rows.shape[1] == len(PARAMETER_NAMES)
              else np.zeros(n, bool))
        idx = np.flatnonzero(ok)
        y0s = np.array([ev.initial_state(rows[k]) for k in idx]).reshape(len(idx), 14)
        tfs = np.array([ev.tf_canonical(rows[k]) for k in idx])
        results: list = [None] * n
        for k, r in zip(idx, self.bprop.propagate_many(y0s, tfs)):
            results[k] = r
        return ok, results

    def batch(self, rows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ev = self.ev
        ok, results = self.propagate_rows(rows)
        n = len(results)
        J = np.full(n, self.ev.j_penalty)
        R = np.full((n, ev.n_residuals), np.nan)
        S = np.full(n, int(Status.INVALID_INPUT), dtype=np.int32)
        fin = [k for k in range(n) if results[k] is not None and results[k].status == Status.OK]
        for k in range(n):
            if results[k] is not None:
                S[k] = int(results[k].status)
        if fin:
            Y = np.array([results[k].y for k in fin])
            pars = np.empty((3, len(fin)))
            pars[0], pars[1] = ev.problem.u_max, ev.problem.c
            pars[2] = [results[k].throttle for k in fin]
            H = self.bprop._diag(np.ascontiguousarray(Y.T), pars=pars)[0]
            for j, k in enumerate(fin):
                y = results[k].y
                res = ev.residuals_at(y, float(H[j]))[0]
                R[k] = res
                if not np.all(np.isfinite(res)):
                    S[k] = int(Status.NON_FINITE)
                elif y[13] >= 0.0:
                    S[k] = int(Status.LAMBDA7F_NONNEGATIVE)
                else:
                    J[k] = float(np.linalg.norm(res))
        return J, R, S
