"""Multiple shooting for a CR3BP leg (paper 001's TPBVP, split in time).

A leg that leaves a spiral (a geocentric orbit of ~100 000 km apogee) and coasts for weeks is
badly conditioned for single shooting (d final state / d lambda(t0) ~ 1e7,
docs/model-facts.md#gto-spiral-sensitivity): Newton
on lambda(t0) alone stalls. Here [0, TOF] is split into `segments` equal pieces; the unknowns
are lambda(t0) and the full state + costate vector at each interior node, the residuals the
continuity at every node and eq. (47) at tf:

  z = [lambda(t0) (n0), y_1 (nn), ..., y_{N-1} (nn)]
  F = [y(seg 0 end) - y_1, ..., y(seg N-2 end) - y_{N-1}, r(tf) - r_f, v(tf) - v_f, lambda_m(tf)]

Fuel laws: n0 = 7, nn = 14 (r, v, m, lambda_r, lambda_v, lambda_m). Energy laws: n0 = 6,
nn = 12 (r, v, lambda_r, lambda_v; m and lambda_m are frozen by those laws and carried).
Everything else (propagators, continuation, bang-bang, Newton, the NLP's tracking) is
LegSolver's: this class only changes the unknowns and the residual, and builds the Jacobian
block by block (a column of segment k moves only segment k's residual; the node's own -I is
exact), so one Jacobian costs about as many propagated TU as a single-shooting one.
"""
from __future__ import annotations

import numpy as np

from orbit_opt.cr3bp.leg import LegSolver
from orbit_opt.propagation.cartesian import Propagation, Status

_ENERGY_IDX = np.r_[0:6, 7:13]       # node variables of the energy laws in the 14-vector


class MultipleShootingLegSolver(LegSolver):
    def __init__(self, spacecraft, constants, segments: int = 4, **kw):
        super().__init__(spacecraft, constants, **kw)
        if int(segments) < 1:
            raise ValueError(f"segments must be >= 1, got {segments!r}")
        self.segments = int(segments)

    # -- layout ------------------------------------------------------------------------------
    @staticmethod
    def _sizes(law):
        return (6, 12) if law.startswith("energy") else (7, 14)

    def n_unknowns(self, law: str) -> int:
        n0, nn = self._sizes(law)
        return n0 + (self.segments - 1) * nn

    def _node_times(self, tof):
        return np.linspace(0.0, float(tof), self.segments + 1)

    def _split(self, z, law):
        n0, nn = self._sizes(law)
        z = np.asarray(z, float)
        return z[:n0], [z[n0 + k * nn: n0 + (k + 1) * nn] for k in range(self.segments - 1)]

    def _node_y(self, node, law, carry):
        """14-vector of a node from its unknowns; energy nodes take m, lambda_m from carry."""
        if not law.startswith("energy"):
            return np.asarray(node, float)
        y = np.array(carry, float)
        y[_ENERGY_IDX] = node
        return y

    def lift(self, x0, tof, z, law, p=1.0) -> np.ndarray:
        """Full unknowns; a shorter z (the t0 costates, e.g. an ACT start or a warm start) is
        lifted by propagating it through the nodes (NaN-free fallback: the t0 state)."""
        z = np.asarray(z, float)
        n = self.n_unknowns(law)
        if len(z) == n:
            return z.copy()
        n0, nn = self._sizes(law)
        if len(z) > n0 and not law.startswith("energy") and len(z) == 6 + 12 * (self.segments - 1):
            return self.fuel_guess(x0, tof, z, 1.0, 0.5)   # an energy z given to a fuel law
        lam0 = np.zeros(n0)
        lam0[:min(n0, len(z))] = z[:n0]
        y = self.initial(x0, lam0)
        out = [lam0]
        ts = self._node_times(tof)
        pr_ = self.propagator(law, p)
        for k in range(self.segments - 1):
            pr = pr_.propagate(y, ts[k + 1] - ts[k])
            if pr.ok:
                y = pr.y
            out.append(y[_ENERGY_IDX] if law.startswith("energy") else y.copy())
        return np.concatenate(out)

    def fuel_guess(self, x0, tof, z_energy, k, lambda_m0) -> np.ndarray:
        """From an energy solution (6 + 12 (N-1)): costates times k, lambda_m = lambda_m0,
        node masses from the energy law's rocket equation."""
        ze = np.asarray(z_energy, float)
        if len(ze) != self.n_unknowns("energy"):
            ze = self.lift(x0, tof, ze[:6], "energy")
        lam0, nodes = self._split(ze, "energy")
        out = [np.concatenate([k * lam0, [lambda_m0]])]
        if nodes:
            pr = self.propagate(x0, ze, tof, "energy_mass", t_grid=self._node_times(tof)[1:-1])
            masses = pr.y_grid[:, 6] if pr.y_grid is not None else np.ones(len(nodes))
            for nd, m in zip(nodes, masses):
                m = m if np.isfinite(m) else 1.0
                out.append(np.concatenate([nd[0:6], [m], k * nd[6:12], [lambda_m0]]))
        return np.concatenate(out)

    # -- propagation and residual -------------------------------------------------------------
    def _segments(self, x0, z, tof, law, p, record=False, t_grid=None):
        """[(t_a, t_b, Propagation)] of every segment from its own start."""
        lam0, nodes = self._split(self.lift(x0, tof, z, law, p), law)
        ts = self._node_times(tof)
        pr_ = self.propagator(law, p)
        y = self.initial(x0, lam0)
        out = []
        for k in range(self.segments):
            if k > 0:
                y = self._node_y(nodes[k - 1], law, carry=out[-1][2].y)
            tg = None
            if t_grid is not None:
                tg = [t - ts[k] for t in t_grid if ts[k] <= t <= ts[k + 1]] or None
            pr = pr_.propagate(y, ts[k + 1] - ts[k], tg)
            out.append((ts[k], ts[k + 1], pr))
            if not pr.ok:
                break
        return out

    def propagate(self, x0, z, tof, law, p=1.0, t_grid=None) -> Propagation:
        """The whole leg, segment by segment (switch times from t0; samples if t_grid)."""
        segs = self._segments(x0, z, tof, law, p, t_grid=t_grid)
        last = segs[-1][2]
        status = Status.OK if all(s[2].ok for s in segs) and len(segs) == self.segments \
            else (last.status if not last.ok else Status.NON_FINITE)
        sw = [ta + t for ta, _, pr in segs for t in pr.switch_times]
        out = Propagation(status, last.y, sw, segs[0][2].initial_throttle)
        if t_grid is not None:
            tg = np.asarray(t_grid, float)
            yg = np.full((len(tg), 14), np.nan)
            ug = np.full(len(tg), np.nan)
            for ta, tb, pr in segs:
                if pr.t_grid is None:
                    continue
                for tt, yy, uu in zip(pr.t_grid, pr.y_grid, pr.u_grid):
                    i = int(np.argmin(np.abs(tg - (ta + tt))))
                    yg[i], ug[i] = yy, uu
            out.t_grid, out.y_grid, out.u_grid = tg, yg, ug
        return out

    def _seg_residual(self, k, y_end, z, law, xf):
        n0, nn = self._sizes(law)
        if k < self.segments - 1:
            _, nodes = self._split(z, law)
            nxt = self._node_y(nodes[k], law, carry=y_end)
            d = y_end - nxt
            return d[_ENERGY_IDX] if law.startswith("energy") else d
        F = y_end[0:6] - np.asarray(xf, float)
        return F if law.startswith("energy") else np.concatenate([F, [y_end[13]]])

    def _res_from_segs(self, segs, z, law, xf):
        n = self.n_unknowns(law)
        if len(segs) < self.segments or not all(s[2].ok for s in segs):
            return np.full(n, 1e3)
        return np.concatenate([self._seg_residual(k, s[2].y, z, law, xf)
                               for k, s in enumerate(segs)])

    def residual(self, x0, xf, tof, z, law, p=1.0):
        z = self.lift(x0, tof, z, law, p)
        segs = self._segments(x0, z, tof, law, p)
        F = self._res_from_segs(segs, z, law, xf)
        return F, self._merge(segs)

    def _merge(self, segs):
        last = segs[-1][2]
        ok = len(segs) == self.segments and all(s[2].ok for s in segs)
        sw = [ta + t for ta, _, pr in segs for t in pr.switch_times]
        return Propagation(Status.OK if ok else (last.status if not last.ok
                                                  else Status.NON_FINITE),
                           last.y, sw, segs[0][2].initial_throttle)

    def jacobian(self, x0, xf, tof, z, law, p=1.0, F0=None, central=None):
        """Block Jacobian by differences: a column of lambda(t0) or of node k moves only the
        residual of the segment it starts; the node's own -I in the previous row is exact."""
        z = self.lift(x0, tof, z, law, p)
        n = len(z)
        n0, nn = self._sizes(law)
        if central is None:
            central = law == "bang_bang"
        if F0 is None:
            F0, _ = self.residual(x0, xf, tof, z, law, p)
        J = np.zeros((n, n))
        ts = self._node_times(tof)
        pr_ = self.propagator(law, p)
        lam0, nodes = self._split(z, law)
        # segment start vectors (energy nodes carry m, lambda_m of the previous segment's end)
        segs = self._segments(x0, z, tof, law, p)
        if len(segs) < self.segments or not all(s[2].ok for s in segs):
            return np.eye(n), F0
        row = lambda k: slice(k * nn, k * nn + (nn if k < self.segments - 1 else n0))
        col0 = lambda k: 0 if k == 0 else n0 + (k - 1) * nn
        for k in range(self.segments):
            ncol = n0 if k == 0 else nn
            base = z[col0(k): col0(k) + ncol]

            def seg_F(v, k=k):
                zz = z.copy()
                zz[col0(k): col0(k) + ncol] = v
                if k == 0:
                    y = self.initial(x0, v)
                else:
                    carry = segs[k - 1][2].y
                    y = self._node_y(v, law, carry)
                pr = pr_.propagate(y, ts[k + 1] - ts[k])
                if not pr.ok:
                    return np.full(row(k).stop - row(k).start, 1e3)
                return self._seg_residual(k, pr.y, zz, law, xf)

            for j in range(ncol):
                h = self.fd_step * max(abs(base[j]), 1e-3)
                vp = base.copy()
                if central:
                    h *= 0.1
                    vp[j] += h
                    vm = base.copy()
                    vm[j] -= h
                    J[row(k), col0(k) + j] = (seg_F(vp) - seg_F(vm)) / (2 * h)
                else:
                    vp[j] += h
                    J[row(k), col0(k) + j] = (seg_F(vp) - F0[row(k)]) / h
            if k > 0:
                J[row(k - 1), col0(k): col0(k) + nn] = -np.eye(nn)
        return J, F0
