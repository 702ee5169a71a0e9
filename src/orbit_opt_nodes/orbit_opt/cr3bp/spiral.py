"""The initial spiral of paper 001 section 5.4.2 (eq. 42): maximum thrust along the synodic
velocity, alpha = v / |v|, from a geocentric parking orbit (here the GTO perigee).

State s = [r (3), v (3), m] in the synodic frame, nondimensional (L, TU) with the mass unit
m0 (m(0) = 1):

    r' = v,   v' = g1(r) + g2(v) + (T_max / m) v / |v|,   m' = -T_max / c       (eqs. 1, 31-34)

The gravity expressions are dynamics/cartesian.gravity_cr3bp (the same g1 + g2 the leg's
indirect system uses, with the same parameter slots PAR_MU, PAR_T, PAR_C); only the control
law differs, so this is a 7-state heyoka system of its own (no costates).

Energies (both reported; `Spiral.energy(kind)`):
- "kepler": geocentric two-body energy of the osculating orbit,
  E_K = |v_inertial|^2 / 2 - (1 - mu) / |r - r_E| [L^2/TU^2], with
  v_inertial = v + z x (r - r_E) (unit angular rate, axes coinciding at the instant);
- "jacobi": E_J = -C / 2 with C = 2 Omega - |v|^2 the Jacobi constant. Along eq. (42)
  dE_J/dt = (T_max / m) |v| > 0 exactly: the synodic tangential thrust raises E_J
  monotonically (a test checks it), while E_K is perturbed by the Moon.
The spiral's mass is closed-form: m(tau) = 1 - (T_max / c) tau.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from functools import lru_cache

import heyoka as hy
import numpy as np

from orbit_opt.cr3bp import ballistic
from orbit_opt.dynamics import cartesian
from orbit_opt.propagation.cache import enable_disk_cache

N_STATE = 7
# 18.39 TU from a 400-km perigee is ~60 revolutions; ~12 000 Taylor steps at tol 1e-15
MAX_STEPS = 400000


@lru_cache(maxsize=None)
def integrator_template():
    """7-state tangential-thrust integrator (tol machine epsilon); copy before use."""
    enable_disk_cache()
    x = list(hy.make_vars("rx", "ry", "rz", "vx", "vy", "vz", "m"))
    r, v, m = x[0:3], x[3:6], x[6]
    T, c = hy.par[cartesian.PAR_T], hy.par[cartesian.PAR_C]
    g = cartesian.gravity_cr3bp(r, v)
    vn = hy.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    rhs = list(v) + [gi + (T / m) * vi / vn for gi, vi in zip(g, v)] + [-T / c + 0.0 * m]
    return hy.taylor_adaptive(list(zip(x, rhs)), [0.5, 0, 0, 0, 0.5, 0, 1.0],
                              pars=[0.01, 0.1, 30.0])


def rhs(s, mu: float, T: float, c: float) -> np.ndarray:
    """s' (7) at one spiral state s (7), numpy (for d x0 / d tau_s)."""
    s = np.asarray(s, float)
    b = ballistic.rhs(s[:6], mu)
    v = s[3:6]
    a = (T / s[6]) * v / np.linalg.norm(v)
    return np.concatenate([b[:3], b[3:6] + a, [-T / c]])


def kepler_energy(s, mu: float) -> float:
    """Geocentric two-body energy E_K [L^2/TU^2] of the synodic state s (6+)."""
    s = np.asarray(s, float)
    rg = s[0:3] - np.array([-mu, 0.0, 0.0])
    v_in = s[3:6] + np.array([-rg[1], rg[0], 0.0])
    return 0.5 * float(v_in @ v_in) - (1.0 - mu) / float(np.linalg.norm(rg))


def jacobi_energy(s, mu: float) -> float:
    """E_J = -C / 2 [L^2/TU^2] (C the Jacobi constant)."""
    return -0.5 * ballistic.jacobi(np.asarray(s, float)[:6], mu)


ENERGIES = {"kepler": kepler_energy, "jacobi": jacobi_energy}


def gto_perigee_state(rp_lu: float, ra_lu: float, omega: float, mu: float) -> np.ndarray:
    """Synodic state (6) at the perigee of a prograde geocentric orbit in the Earth-Moon plane
    with perigee radius rp_lu and apogee radius ra_lu [L], whose apsidal line makes the angle
    omega [rad] with the synodic x axis (paper 001 section 5.4.1's omega). Inertial perigee
    speed sqrt(GM_E (2/r_p - 2/(r_p + r_a))) with GM_E = 1 - mu; v_synodic = v_inertial -
    z x r_geocentric."""
    if not (0.0 < rp_lu <= ra_lu):
        raise ValueError(f"need 0 < perigee radius <= apogee radius, got {rp_lu}, {ra_lu}")
    co, so = math.cos(omega), math.sin(omega)
    vp = math.sqrt((1.0 - mu) * (2.0 / rp_lu - 2.0 / (rp_lu + ra_lu)))
    rg = rp_lu * np.array([co, so, 0.0])
    v_in = vp * np.array([-so, co, 0.0])
    v_syn = v_in - np.array([-rg[1], rg[0], 0.0])
    return np.concatenate([rg + np.array([-mu, 0.0, 0.0]), v_syn])


def gto_kick_direction(omega: float, alpha0: float, delta0: float) -> np.ndarray:
    """Unit vector of an initial impulse at the GTO perigee (paper 001 section 5.4.1's
    u_(alpha, delta)), in the perigee's local frame as for the circular departure
    (problems.kick_direction): u_t along the perigee velocity (inertial) = (-sin omega,
    cos omega, 0), u_r radial = (cos omega, sin omega, 0), u_h = u_r x u_t = (0, 0, 1);
        u = cos(delta0) (cos(alpha0) u_t + sin(alpha0) u_r) + sin(delta0) u_h.
    (0, 0) is a prograde (tangential) kick."""
    co, so = math.cos(omega), math.sin(omega)
    cd = math.cos(delta0)
    ca, sa = math.cos(alpha0), math.sin(alpha0)
    return np.array([cd * (-ca * so + sa * co), cd * (ca * co + sa * so), math.sin(delta0)])


def gto_start_state(rp_lu: float, ra_lu: float, omega: float, mu: float, dv0_vu: float = 0.0,
                    alpha0: float = 0.0, delta0: float = 0.0) -> np.ndarray:
    """The GTO perigee state (gto_perigee_state) plus an impulse dv0_vu [L/TU] along
    gto_kick_direction(omega, alpha0, delta0), added to the velocity (the same vector in
    the inertial and the synodic frame: the position does not change). dv0_vu = 0 returns
    gto_perigee_state itself."""
    s = gto_perigee_state(rp_lu, ra_lu, omega, mu)
    if dv0_vu:
        s[3:6] = s[3:6] + dv0_vu * gto_kick_direction(omega, alpha0, delta0)
    return s


@dataclass
class Spiral:
    """One propagated spiral from state0 (6) at m = 1 over [0, duration] TU, with the
    heyoka continuous output (Taylor polynomials, the integrator's own accuracy)."""
    state0: np.ndarray
    duration: float
    mu: float
    T: float                  # T_max in m0 L / TU^2
    c: float                  # Isp g0 in L / TU
    _out: object = None
    steps: int = 0

    def state(self, tau: float) -> np.ndarray:
        """[r, v, m] (7) at tau in [0, duration] TU."""
        tau = float(tau)
        if not (0.0 <= tau <= self.duration * (1 + 1e-12)):
            raise ValueError(f"tau_s = {tau} outside the spiral [0, {self.duration}] TU")
        if tau == 0.0:
            return np.concatenate([self.state0, [1.0]])
        return np.array(self._out(min(tau, self.duration)), float)

    def rate(self, tau: float) -> np.ndarray:
        """d state / d tau (7)."""
        return rhs(self.state(tau), self.mu, self.T, self.c)

    def mass(self, tau: float) -> float:
        return 1.0 - self.T / self.c * float(tau)

    def energy(self, tau: float, kind: str = "kepler") -> float:
        return ENERGIES[kind](self.state(tau), self.mu)


def propagate(state0, duration: float, mu: float, T: float, c: float, tol: float = 0.0,
              dense: bool = True) -> Spiral:
    """The spiral from state0 (6, m = 1) over `duration` TU (eq. 42)."""
    state0 = np.asarray(state0, float)[:6]
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"spiral duration must be > 0 TU, got {duration!r}")
    if T / c * duration >= 1.0:
        raise ValueError("the spiral burns all the mass before its end")
    ta = copy.copy(integrator_template())
    ta.pars[cartesian.PAR_MU] = mu
    ta.pars[cartesian.PAR_T] = T
    ta.pars[cartesian.PAR_C] = c
    ta.time = 0.0
    ta.state[:] = np.concatenate([state0, [1.0]])
    oc, _, _, n, cout, _ = ta.propagate_until(float(duration), max_steps=MAX_STEPS,
                                              c_output=dense)
    if oc != hy.taylor_outcome.time_limit or not np.all(np.isfinite(ta.state)):
        raise RuntimeError(f"spiral propagation stopped early at t = {ta.time}: {oc}")
    return Spiral(state0, float(duration), mu, T, c, cout, int(n))


def end_state(state0, duration, mu, T, c) -> np.ndarray:
    """[r, v, m] at the end of the spiral, without dense output."""
    ta = copy.copy(integrator_template())
    ta.pars[cartesian.PAR_MU] = mu
    ta.pars[cartesian.PAR_T] = T
    ta.pars[cartesian.PAR_C] = c
    ta.time = 0.0
    ta.state[:] = np.concatenate([np.asarray(state0, float)[:6], [1.0]])
    oc = ta.propagate_until(float(duration), max_steps=MAX_STEPS)[0]
    if oc != hy.taylor_outcome.time_limit or not np.all(np.isfinite(ta.state)):
        raise RuntimeError(f"spiral propagation stopped early at t = {ta.time}: {oc}")
    return np.array(ta.state)


def final_energy(state0, duration, mu, T, c, kind="kepler") -> float:
    """Energy at the end of the spiral (the omega search's objective)."""
    return ENERGIES[kind](end_state(state0, duration, mu, T, c), mu)
