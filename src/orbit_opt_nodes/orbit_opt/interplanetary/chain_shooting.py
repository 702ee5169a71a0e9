"""Indirect multiple shooting over a chain of nodes (paper 001 section 3.1, Table 1, eqs. 15-24).

A chain is node 0 (departure) -> interior nodes -> final node, one leg between consecutive
nodes, all epochs fixed (they are chi variables of the outer NLP). Each leg starts from the
'+' side of its node: the node's decision variables xi (a block of unknowns) plus what the
node fixes (body position/velocity, m0). At the next node the propagated '-' side must meet
that node's constraints Psi. Node types and their blocks (fuel laws; the energy problem has
no m / lambda_m, so those entries are dropped):

  departure       lambda_r, lambda_v, lambda_m          r = r_b, v = v_b + v_inf u, m = m0,
                                                        u given; with a free direction the
                  (free u: lambda_r, nu, alpha, delta,  transversality lambda_v(t0) = -nu u
                   lambda_m)                            is built in: u = u(alpha, delta) in
                                                        the body's (v_b, h_b x v_b, h_b) frame
  free_point      r, v, m, lambda_r, lambda_v, lambda_m Psi: all 14 continuous
  flyby           v, m, lambda_r, lambda_v, lambda_m    Psi: r^- = r_b, v, m, lambda_v,
                                                        lambda_m continuous; lambda_r jumps
                                                        (the multiplier of r(t_i) = r_b(t_i))
  rendezvous      m, lambda_r, lambda_v, lambda_m       Psi: r^- = r_b, v^- = v_b, m and
                                                        lambda_m continuous; leaves the body
                                                        after stay_s (r_b, v_b at t + stay)
  gravity_assist  v+, m, lambda_r, lambda_v+, lambda_m, Psi: r^- = r_b,
                  pi1, pi2                              g1 = |v_inf+|^2 - |v_inf-|^2 = 0,
                                                        g2 = v_inf-.v_inf+ - |v_inf-|^2 cos d = 0
                                                        with sin(d/2) = 1/(1 + r_p v_inf^2/mu_b),
                                                        r_p fixed (a chi variable, so its bound
                                                        r_p >= r_p,min is a bound of the NLP),
                                                        m, lambda_m continuous and (eqs. 16-17)
                                                        lambda_v^- =  pi.dg/dv^-,
                                                        lambda_v^+ = -pi.dg/dv^+
  final rendezvous  (none)                              r = r_b, v = v_b, lambda_m = 0 (eq. 23)
  final flyby       (none) | nu                          r = r_b, lambda_m = 0 and either
                                                        lambda_v = 0 (free velocity) or, with
                                                        |v_inf| given, |v - v_b| = v_inf and
                                                        lambda_v = nu (v - v_b) (eq. 22)

The paper's Table 1 writes the gravity assist with one multiplier (the |v_inf| constraint
only). With r_p fixed the turn angle is a second constraint, hence two multipliers here; the
count of unknowns and residuals is then equal (13 and 13).

The Jacobian is assembled by blocks: the end state of leg k depends only on block k, so one
finite-difference sweep costs sum_k (n_k + 1) leg propagations; the node residuals are cheap
closed forms differenced separately. Newton: MINPACK hybrid (scipy root 'hybr'), then
Levenberg-Marquardt if that stalls. Internal units as in shooting.py (L, TU, M = m0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from orbit_opt.constants import (
    AU_KM,  # IAU 2012; DE421's own AU differs by 0.3 m, irrelevant here
    G0_M_S2,
)
from orbit_opt.interplanetary.scaling import Scaling
from orbit_opt.propagation.cartesian import LegPropagator, Propagation
from orbit_opt.shooting import newton

INTERIOR_TYPES = ("free_point", "flyby", "rendezvous", "gravity_assist")
FINAL_TYPES = ("rendezvous", "flyby")


class ChainError(ValueError):
    """A ChainProblem field is invalid; the message names the field."""


@dataclass(frozen=True)
class ChainNode:
    """One node at a fixed epoch, physical units (km, km/s, s)."""
    type: str                         # departure | free_point | flyby | rendezvous | gravity_assist
    t_s: float                        # epoch [s] from any common origin
    r_km: tuple | None = None         # body position at t (None for free points)
    v_km_s: tuple | None = None       # body velocity at t
    stay_s: float = 0.0               # rendezvous: leaves the body at t + stay_s
    r_out_km: tuple | None = None     # body state at t + stay_s (rendezvous with a stay)
    v_out_km_s: tuple | None = None
    vinf_km_s: float | None = 0.0     # departure |v_inf|; final flyby |v_inf| (None: free)
    vinf_direction: tuple | None = None   # departure: None = transversality
    mu_body_km3_s2: float | None = None   # gravity assist
    rp_km: float | None = None            # gravity assist pericentre radius (chi)
    label: str = ""


@dataclass(frozen=True)
class ChainProblem:
    nodes: tuple
    m0_kg: float
    thrust_n: float
    isp_s: float
    mu_km3_s2: float
    g0_m_s2: float = G0_M_S2
    gravity: str = "two_body"
    length_km: float = AU_KM
    tol: float = 1e-13

    def __post_init__(self):
        n = self.nodes
        if len(n) < 2:
            raise ChainError("nodes must hold a departure and a final node")
        if n[0].type != "departure":
            raise ChainError(f"nodes[0].type must be 'departure', got {n[0].type!r}")
        for i, nd in enumerate(n[1:-1], 1):
            if nd.type not in INTERIOR_TYPES:
                raise ChainError(f"nodes[{i}].type must be one of {INTERIOR_TYPES}, got {nd.type!r}")
        if n[-1].type not in FINAL_TYPES:
            raise ChainError(f"nodes[-1].type must be one of {FINAL_TYPES}, got {n[-1].type!r}")
        for i, nd in enumerate(n):
            if nd.type != "free_point" and (nd.r_km is None or nd.v_km_s is None):
                raise ChainError(f"nodes[{i}] ({nd.type}) needs the body's r_km and v_km_s")
            if nd.type == "gravity_assist" and not (nd.mu_body_km3_s2 and nd.rp_km
                                                     and nd.rp_km > 0 and nd.mu_body_km3_s2 > 0):
                raise ChainError(f"nodes[{i}] (gravity_assist) needs mu_body_km3_s2 > 0, rp_km > 0")
            if nd.stay_s < 0 or (nd.stay_s > 0 and nd.type != "rendezvous"):
                raise ChainError(f"nodes[{i}].stay_s must be >= 0 and only for a rendezvous")
        for k in range(len(n) - 1):
            if self.leg_duration_s(k) <= 0:
                raise ChainError(f"leg {k} has a non-positive duration")
        for name in ("m0_kg", "thrust_n", "isp_s", "mu_km3_s2", "g0_m_s2", "length_km", "tol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ChainError(f"{name} must be positive and finite, got {v!r}")

    def leg_start_s(self, k: int) -> float:
        nd = self.nodes[k]
        return nd.t_s + nd.stay_s

    def leg_duration_s(self, k: int) -> float:
        return self.nodes[k + 1].t_s - self.leg_start_s(k)

    @property
    def n_legs(self) -> int:
        return len(self.nodes) - 1

    @property
    def scaling(self) -> Scaling:
        return Scaling(self.length_km, self.mu_km3_s2, self.m0_kg)


def _blocks(node: ChainNode, energy: bool, final: bool) -> list:
    """Names and sizes of the node's decision variables."""
    m = [] if energy else [("m", 1)]
    lm = [] if energy else [("lm", 1)]
    lam = [("lr", 3), ("lv", 3)] + lm
    if final:
        if node.type == "flyby" and node.vinf_km_s is not None and node.vinf_km_s > 0:
            return [("nu", 1)]
        return []
    t = node.type
    if t == "departure":
        if node.vinf_km_s and node.vinf_direction is None:
            # free v_inf direction: lambda_v(t0) = -nu u(alpha, delta) (transversality,
            # eq. 15), so the direction stays defined when lambda_v(t0) -> 0
            return [("lr", 3), ("nu", 1), ("ang", 2)] + lm
        return lam
    if t == "free_point":
        return [("r", 3), ("v", 3)] + m + lam
    if t == "flyby":
        return [("v", 3)] + m + lam
    if t == "rendezvous":
        return m + lam
    if t == "gravity_assist":
        return [("v", 3)] + m + lam + [("pi", 2)]
    raise ChainError(f"unknown node type {t!r}")


@dataclass
class ChainResult:
    z: np.ndarray
    residual: np.ndarray
    converged: bool
    nfev: int
    legs: list                 # Propagation per leg (at z)
    starts: list               # 14-vector at each leg start (internal)

    @property
    def residual_norm(self) -> float:
        return float(np.linalg.norm(self.residual))


class MultiShooter:
    """Residual, block Jacobian and Newton solve of a chain for one throttle law."""

    def __init__(self, problem: ChainProblem, law: str, p: float = 1.0, ftol: float = 1e-10,
                 fd_step: float = 1e-7):
        self.problem = problem
        self.law = law
        self.p = p
        self.ftol = ftol
        self.fd_step = fd_step
        self.energy = law.startswith("energy")
        sc = problem.scaling
        self.sc = sc
        self.thrust = sc.thrust(problem.thrust_n)
        self.c = sc.exhaust_speed(problem.isp_s, problem.g0_m_s2)
        self.prop = LegPropagator(problem.gravity, law, problem.tol, 1.0, self.thrust, self.c, p)
        L, V = sc.length_km, sc.vu_km_s
        self.nodes = problem.nodes
        self.N = problem.n_legs
        self.dt = [problem.leg_duration_s(k) / sc.tu_s for k in range(self.N)]
        # body data in internal units
        self.rb, self.vb, self.rb_out, self.vb_out = [], [], [], []
        for nd in self.nodes:
            r = None if nd.r_km is None else np.asarray(nd.r_km, float) / L
            v = None if nd.v_km_s is None else np.asarray(nd.v_km_s, float) / V
            self.rb.append(r)
            self.vb.append(v)
            ro = r if nd.r_out_km is None else np.asarray(nd.r_out_km, float) / L
            vo = v if nd.v_out_km_s is None else np.asarray(nd.v_out_km_s, float) / V
            self.rb_out.append(ro)
            self.vb_out.append(vo)
        self.vinf0 = (self.nodes[0].vinf_km_s or 0.0) / V
        self.layout = []           # per node: (offset, size, {name: slice})
        off = 0
        for j, nd in enumerate(self.nodes):
            names = _blocks(nd, self.energy, j == self.N)
            sl, o = {}, off
            for name, n in names:
                sl[name] = slice(o, o + n)
                o += n
            self.layout.append((off, o - off, sl))
            off = o
        self.n = off
        self.direction_override = None   # departure v_inf direction (continuation aid)

    # --- unknowns <-> states ---------------------------------------------------------------
    def block(self, z, j):
        off, n, sl = self.layout[j]
        return {k: np.asarray(z[s], float) for k, s in sl.items()}

    def set_p(self, p: float):
        self.p = p
        self.prop.set_p(p)

    @property
    def departure_frame(self) -> np.ndarray:
        """Rows e1 = v_b, e2 = h_b x v_b, e3 = h_b (unit) at the departure body."""
        vb, rb = self.vb[0], self.rb[0]
        e1 = vb / np.linalg.norm(vb)
        e3 = np.cross(rb, vb)
        e3 /= np.linalg.norm(e3)
        return np.array([e1, np.cross(e3, e1), e3])

    def angles_of(self, u) -> np.ndarray:
        """(alpha, delta) of a unit vector u in departure_frame."""
        c = self.departure_frame @ (np.asarray(u, float) / np.linalg.norm(u))
        return np.array([np.arctan2(c[1], c[0]), np.arcsin(np.clip(c[2], -1.0, 1.0))])

    def direction_of(self, ang) -> np.ndarray:
        a, d = ang
        return self.departure_frame.T @ np.array([np.cos(d) * np.cos(a), np.cos(d) * np.sin(a),
                                                  np.sin(d)])

    def departure_direction(self, lv=None, ang=None):
        nd = self.nodes[0]
        d = self.direction_override if self.direction_override is not None else nd.vinf_direction
        if d is not None:
            d = np.asarray(d, float)
            return d / np.linalg.norm(d)
        if ang is not None:
            return self.direction_of(ang)
        n = np.linalg.norm(lv)
        if n == 0.0:
            return self.vb[0] / np.linalg.norm(self.vb[0])
        return -np.asarray(lv) / n

    def departure_block(self, lr, lv, lm=None, u=None) -> dict:
        """Node-0 unknowns from lambda_r, lambda_v (and lambda_m) at t0, in this layout."""
        sl = self.layout[0][2]
        d = {"lr": np.asarray(lr, float)}
        if "ang" in sl:
            n = float(np.linalg.norm(lv))
            if u is None:
                u = -np.asarray(lv) / n if n > 0 else self.vb[0]
            d["nu"], d["ang"] = np.array([n]), self.angles_of(u)
        else:
            d["lv"] = np.asarray(lv, float)
        if lm is not None:
            d["lm"] = np.atleast_1d(np.asarray(lm, float))
        return d

    def start_state(self, k: int, z) -> np.ndarray:
        """14-vector at the start of leg k (the '+' side of node k)."""
        b = self.block(z, k)
        t = self.nodes[k].type
        lm = b["lm"] if "lm" in b else np.zeros(1)
        m = b["m"] if "m" in b else np.ones(1)
        if t == "departure":
            if "ang" in b:
                # nu of either sign: both are extremals of the direction; nu > 0 is the
                # primer direction, nu < 0 the anti-primer one (an excess |v_inf| the optimum
                # would rather shed). Which one is the maximum of m_f is a second-order
                # question: multileg.direction_check rotates u and re-solves.
                u = self.departure_direction(ang=b["ang"])
                lv = -b["nu"][0] * u
                if self.direction_override is not None:
                    u = self.departure_direction()
            else:
                lv = b["lv"]
                u = self.departure_direction(lv) if self.vinf0 else None
            v = self.vb[0] + self.vinf0 * u if self.vinf0 else self.vb[0]
            return np.concatenate([self.rb[0], v, [1.0], b["lr"], lv, lm])
        if t == "free_point":
            return np.concatenate([b["r"], b["v"], m, b["lr"], b["lv"], lm])
        if t in ("flyby", "gravity_assist"):
            return np.concatenate([self.rb[k], b["v"], m, b["lr"], b["lv"], lm])
        if t == "rendezvous":
            return np.concatenate([self.rb_out[k], self.vb_out[k], m, b["lr"], b["lv"], lm])
        raise ChainError(t)

    def _ga_terms(self, j, vm, vp):
        """(g1, g2, dg/dv^- rows, dg/dv^+ rows) of the gravity assist at node j."""
        nd = self.nodes[j]
        sc = self.sc
        mu_b = nd.mu_body_km3_s2 / (sc.length_km ** 3 / sc.tu_s ** 2)
        rp = nd.rp_km / sc.length_km
        a, b = vm - self.vb[j], vp - self.vb[j]
        w = a @ a
        e = 1.0 + rp * w / mu_b
        C = 1.0 - 2.0 / e ** 2
        dC = 4.0 / e ** 3 * rp / mu_b
        g1 = b @ b - w
        g2 = a @ b - w * C
        dg_dm = np.array([-2.0 * a, b - 2.0 * (C + w * dC) * a])
        dg_dp = np.array([2.0 * b, a])
        return g1, g2, dg_dm, dg_dp

    def node_residual(self, j: int, y, z) -> np.ndarray:
        """Psi^j from the '-' side y (14) of node j and the unknowns z."""
        nd = self.nodes[j]
        b = self.block(z, j)
        r, v, m, lr, lv, lm = y[0:3], y[3:6], y[6:7], y[7:10], y[10:13], y[13:14]
        E = self.energy
        if j == self.N:       # final node
            out = [r - self.rb[j]]
            if nd.type == "rendezvous" or nd.vinf_km_s == 0:
                out.append(v - self.vb[j])          # (a flyby with v_inf = 0 is a rendezvous)
            elif nd.vinf_km_s is None:
                out.append(lv)                      # free arrival velocity
            else:
                vinf = nd.vinf_km_s / self.sc.vu_km_s
                a = v - self.vb[j]
                out += [lv - b["nu"] * a, [np.linalg.norm(a) - vinf]]
            if not E:
                out.append(lm)
            return np.concatenate(out)
        t = nd.type
        if t == "free_point":
            out = [r - b["r"], v - b["v"]] + ([] if E else [m - b["m"]]) + [lr - b["lr"], lv - b["lv"]]
            if not E:
                out.append(lm - b["lm"])
            return np.concatenate(out)
        if t == "flyby":
            out = [r - self.rb[j], v - b["v"]] + ([] if E else [m - b["m"]]) + [lv - b["lv"]]
            if not E:
                out.append(lm - b["lm"])
            return np.concatenate(out)
        if t == "rendezvous":
            out = [r - self.rb[j], v - self.vb[j]]
            if not E:
                out += [m - b["m"], lm - b["lm"]]
            return np.concatenate(out)
        if t == "gravity_assist":
            g1, g2, dgm, dgp = self._ga_terms(j, v, b["v"])
            pi = b["pi"]
            out = [r - self.rb[j], [g1, g2]] + ([] if E else [m - b["m"]])
            out += [lv - pi @ dgm, b["lv"] + pi @ dgp]
            if not E:
                out.append(lm - b["lm"])
            return np.concatenate(out)
        raise ChainError(t)

    # --- evaluation ----------------------------------------------------------------------------
    def propagate_leg(self, k, y0, t_grid=None) -> Propagation:
        return self.prop.propagate(y0, self.dt[k], t_grid)

    def residual(self, z, jac: bool = False):
        z = np.asarray(z, float)
        legs, starts, ends, dends = [], [], [], []
        bad = False
        for k in range(self.N):
            y0 = self.start_state(k, z)
            pr = self.propagate_leg(k, y0)
            legs.append(pr)
            starts.append(y0)
            bad |= not pr.ok
            ends.append(pr.y if pr.ok else np.full(14, np.nan))
            if jac:
                off, n, _ = self.layout[k]
                D = np.zeros((14, n))
                for i in range(n):
                    h = self.fd_step * max(abs(z[off + i]), 0.1)
                    zp = z.copy()
                    zp[off + i] += h
                    pp = self.propagate_leg(k, self.start_state(k, zp))
                    D[:, i] = (pp.y - ends[k]) / h if pp.ok else 0.0
                dends.append(D)
        rows = [self.node_residual(j, ends[j - 1], z) for j in range(1, self.N + 1)]
        F = np.concatenate(rows)
        if bad or not np.all(np.isfinite(F)):
            F = np.where(np.isfinite(F), F, 1e3)
            if bad:
                F = np.full_like(F, 1e3)
        if not jac:
            return F, legs, starts
        J = np.zeros((len(F), self.n))
        r0 = 0
        for j in range(1, self.N + 1):
            Fj = rows[j - 1]
            nr = len(Fj)
            y = ends[j - 1]
            # d Psi_j / d y^- (closed form, differenced)
            Dy = np.zeros((nr, 14))
            for i in range(14):
                h = 1e-7 * max(abs(y[i]), 0.1)
                yp = y.copy()
                yp[i] += h
                Dy[:, i] = (self.node_residual(j, yp, z) - Fj) / h
            off, n, _ = self.layout[j - 1]
            J[r0:r0 + nr, off:off + n] = Dy @ dends[j - 1]
            off, n, _ = self.layout[j]
            for i in range(n):
                h = 1e-7 * max(abs(z[off + i]), 0.1)
                zp = z.copy()
                zp[off + i] += h
                J[r0:r0 + nr, off + i] += (self.node_residual(j, y, zp) - Fj) / h
            r0 += nr
        return F, legs, starts, J

    def solve(self, z0, max_nfev: int = 60, offset=None) -> ChainResult:
        """Newton on F(z) - offset (offset: Newton-homotopy term, default none)."""
        z0 = np.asarray(z0, float)
        count = [0]
        off = 0.0 if offset is None else np.asarray(offset, float)

        def fun(z):
            count[0] += 1
            return self.residual(z)[0] - off

        def jac(z):
            count[0] += 1
            return self.residual(z, jac=True)[3]

        best = newton.hybrid(lambda z: (fun(z), True), z0, jacobian=lambda z, F0: jac(z),
                             max_nfev=max_nfev)
        try:
            F = self.residual(best)[0] - off
            if not np.linalg.norm(F) < self.ftol:
                sol2 = root(fun, best, jac=jac, method="lm",
                            options={"xtol": 1e-15, "ftol": 1e-15, "maxiter": max_nfev // 2})
                F2 = self.residual(sol2.x)[0] - off
                if np.linalg.norm(F2) < np.linalg.norm(F):
                    best = sol2.x
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            best = z0
        F, legs, starts = self.residual(best)
        F = F - off
        ok = bool(all(p.ok for p in legs) and np.linalg.norm(F) < self.ftol)
        return ChainResult(best, F, ok, count[0], legs, starts)

    def solve_homotopy(self, z0, max_nfev: int = 60, first_step: float = 0.25,
                       min_step: float = 1e-3, on_step=None) -> ChainResult:
        """Newton homotopy H(z, s) = F(z) - (1 - s) F(z0), s: 0 -> 1 with adaptive steps.

        z0 solves s = 0 exactly; each step starts from the previous solution. Used when the
        start is far (multi-revolution energy chains: the leg-wise solution has large
        costate jumps at the free points and plain Newton stalls)."""
        z = np.asarray(z0, float)
        F0 = self.residual(z)[0]
        s, ds, nfev = 0.0, first_step, 0
        while s < 1.0:
            s_try = min(1.0, s + ds)
            r = self.solve(z, max_nfev=max_nfev, offset=(1.0 - s_try) * F0)
            nfev += r.nfev
            if r.converged:
                z, s = r.z, s_try
                if on_step is not None:
                    on_step(s, r)
                ds = min(2.0 * ds, 1.0)
            else:
                ds *= 0.5
                if ds < min_step:
                    break
        r = self.solve(z, max_nfev=max_nfev) if s >= 1.0 else r
        r.nfev = nfev + r.nfev
        return r

    # --- helpers -------------------------------------------------------------------------------
    def pack(self, values: list) -> np.ndarray:
        """z from a per-node list of {name: array} (missing names: zeros)."""
        z = np.zeros(self.n)
        for j, (off, n, sl) in enumerate(self.layout):
            vals = values[j] if j < len(values) and values[j] is not None else {}
            for name, s in sl.items():
                if name in vals:
                    z[s] = np.asarray(vals[name], float)
        return z

    def unpack(self, z) -> list:
        return [self.block(z, j) for j in range(len(self.nodes))]

    def m_f(self, res: ChainResult) -> float:
        return float(res.legs[-1].y[6] * self.problem.m0_kg)
