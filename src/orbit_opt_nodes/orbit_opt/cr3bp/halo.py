"""Halo orbits about L1 and L2 of the CR3BP (paper 001 sections 5.4.1 and 5.5).

The paper targets (and departs from) "A_z = 8000 km" halos and places a point on one by a
time variable tau_h in [0, T_h]. This module builds those orbits.

Amplitude. A_z is the |z| of the orbit where it crosses the x-z plane (y = 0) at the
reference crossing below. With mu = 1/(1 + 81.30056) and L = 384 400 km this definition
reproduces the paper's Table 9 periods (2.7459 TU at L1, 3.4086 TU at L2). A halo is not
symmetric in z: the other crossing has the opposite sign of z and a different |z| (L1, 8000
km: -6910 km; L2: -11 209 km), and the largest |z| is not A_z.

Branches. "north": z = +A_z at the reference crossing; "south": its mirror image in the x-y
plane (z -> -z, v_z -> -v_z), an exact symmetry of eqs. 31-34.

Phase tau_h. tau_h = 0 at the reference crossing: the x-z-plane crossing continued from
Richardson's tau_1 = 0 point, i.e. for the moderate amplitudes of the paper the one on the
Earth side of the libration point (x0 < x_Li), where the motion is in +y (v_y0 > 0; the
orbit runs clockwise seen from +z). tau_h is the ballistic time from there (TU of the
system): tau_h = T_h / 2 is the other crossing. `HaloOrbit.state` accepts any finite tau_h
and reduces it mod T_h.

Table 5's tau_h = 3.33 TU (> T_h = 2.7459 TU) is discussed, with the measurements, in
docs/research-log/cr3bp-halo.md. In short:
- It is not another family member: measured L1 halo periods are 1.80-2.79 TU over A_z =
  1000-90 000 km, and below 3.12 TU even when the family is continued to z0 = 382 000 km.
- It is not a time unit either: T_h >= 3.33 would need a unit <= 309 382 s, and every
  CR3BP unit is >= 375 190 s.
- It is not a shift of the tau_h origin, which cannot make the range longer.
- It is consistent with a phase past one period (3.33 mod T_h = 0.5841 TU, the same point),
  or with the L2 bound 3.4086 having been used. Days (3.33 d = 0.767 TU) is less likely.

Construction.
1. First guess from Richardson's third-order analytic solution (Richardson 1980, Celestial
   Mechanics 22, 241-253), with its amplitude A_z^R solved so that z at tau_1 = 0 equals the
   requested crossing z (A_z^R and the crossing z differ at third order).
2. Symmetric differential correction: from s0 = [x0, 0, z0, 0, v_y0, 0] with z0 = +A_z / L
   fixed, propagate state + STM to the next y = 0 crossing (a heyoka terminal event, so the
   crossing time is exact to the integrator tolerance) and drive v_x and v_z there to zero
   by Newton on (x0, v_y0), with the crossing-time sensitivity folded in:
       d(v_x, v_z)_f = [Phi_{3,5 ; 0,4} - (a_x, a_z)_f Phi_{1 ; 0,4} / v_yf] d(x0, v_y0).
   Then T_h = 2 t_f. Stops at |v_x|, |v_z| < 1e-13 (accepts <= 1e-12).
3. If the analytic guess is too far (large A_z), natural-parameter continuation in z0 from
   an amplitude where it converges (or from the nearest orbit already in the disk cache), in
   steps of at most 500 km, secant predictor, halving the step on a failure.
An A_z for which the correction does not converge (or converges to an orbit that is not a
halo about the requested point) is reported as a ValueError naming A_z_km.

Caches. An in-process lru_cache (the same object back for the same request) and a JSON
table on disk, `halos.json` in $ORBIT_OPT_HALO_CACHE (default ~/.cache/orbit_opt/halos;
"off" disables it). Entries store the initial state and period in full double precision and
are keyed by libration point, branch, A_z [km], mu and L; each load is re-verified by one
propagation over T_h (a corrupt or foreign entry is recomputed, not trusted).
"""
from __future__ import annotations

import json
import math
import os
import threading
from dataclasses import dataclass, field
from functools import lru_cache

import heyoka as hy
import numpy as np

from orbit_opt.cr3bp import ballistic
from orbit_opt.cr3bp.earth_moon import EARTH_MOON, SystemConstants, gamma, libration_point

HALO_POINTS = ("L1", "L2")
BRANCHES = ("north", "south")

RES_POLISH = 1e-13        # Newton continues until |v_x|, |v_z| at the crossing are below this
RES_ACCEPT = 1e-12        # ... and gives up if it cannot get below this
MAX_NEWTON = 25
CONTINUATION_STEP_KM = 500.0
CONTINUATION_MIN_STEP_KM = 15.0
PERIODICITY_ACCEPT = 1e-9  # a cached entry failing this after one period is recomputed
_CACHE_VERSION = 1


# ---------------------------------------------------------------------------------------
# Richardson's third-order approximation
# ---------------------------------------------------------------------------------------

@lru_cache(maxsize=16)
def richardson_coefficients(mu: float, point: str) -> dict:
    """Richardson (1980) coefficients in the L_i frame (origin at L_i, axes parallel to the
    synodic ones, lengths in units of gamma = |x_Li - (1 - mu)|).

    Parameters
    ----------
    mu : float
        The CR3BP mass parameter.
    point : str
        "L1" or "L2".

    Returns
    -------
    dict
        gamma, lam (in-plane frequency), k, the a_ij, b_ij, d_ij, s1, s2, l1, l2 and Delta of
        the third-order solution (cached per (mu, point)).
    """
    g = gamma(mu, point)
    sgn = 1.0 if point == "L1" else -1.0      # upper/lower sign of Richardson's c_n

    def c(n):  # Legendre coefficients of the potential expanded about L_i
        primary1 = (-1) ** n * (1 - mu) * g ** (n + 1) / (1 - sgn * g) ** (n + 1)
        return (sgn ** n * mu + primary1) / g ** 3

    c2, c3, c4 = c(2), c(3), c(4)
    lam = math.sqrt((2 - c2 + math.sqrt(9 * c2 ** 2 - 8 * c2)) / 2)   # in-plane frequency
    k = 2 * lam / (lam ** 2 + 1 - c2)
    d1 = 3 * lam ** 2 / k * (k * (6 * lam ** 2 - 1) - 2 * lam)
    d2 = 8 * lam ** 2 / k * (k * (11 * lam ** 2 - 1) - 2 * lam)
    a21 = 3 * c3 * (k ** 2 - 2) / (4 * (1 + 2 * c2))
    a22 = 3 * c3 / (4 * (1 + 2 * c2))
    a23 = -3 * c3 * lam / (4 * k * d1) * (3 * k ** 3 * lam - 6 * k * (k - lam) + 4)
    a24 = -3 * c3 * lam / (4 * k * d1) * (2 + 3 * k * lam)
    b21 = -3 * c3 * lam / (2 * d1) * (3 * k * lam - 4)
    b22 = 3 * c3 * lam / d1
    d21 = -c3 / (2 * lam ** 2)
    a31 = (-9 * lam / (4 * d2) * (4 * c3 * (k * a23 - b21) + k * c4 * (4 + k ** 2))
           + (9 * lam ** 2 + 1 - c2) / (2 * d2)
           * (3 * c3 * (2 * a23 - k * b21) + c4 * (2 + 3 * k ** 2)))
    a32 = -1 / d2 * (9 * lam / 4 * (4 * c3 * (k * a24 - b22) + k * c4)
                     + 1.5 * (9 * lam ** 2 + 1 - c2) * (c3 * (k * b22 + d21 - 2 * a24) - c4))
    b31 = 3 / (8 * d2) * (8 * lam * (3 * c3 * (k * b21 - 2 * a23) - c4 * (2 + 3 * k ** 2))
                          + (9 * lam ** 2 + 1 + 2 * c2)
                          * (4 * c3 * (k * a23 - b21) + k * c4 * (4 + k ** 2)))
    b32 = 1 / d2 * (9 * lam * (c3 * (k * b22 + d21 - 2 * a24) - c4)
                    + 3 / 8 * (9 * lam ** 2 + 1 + 2 * c2) * (4 * c3 * (k * a24 - b22) + k * c4))
    d31 = 3 / (64 * lam ** 2) * (4 * c3 * a24 + c4)
    d32 = 3 / (64 * lam ** 2) * (4 * c3 * (a23 - d21) + c4 * (4 + k ** 2))
    a1 = -1.5 * c3 * (2 * a21 + a23 + 5 * d21) - 3 / 8 * c4 * (12 - k ** 2)
    a2 = 1.5 * c3 * (a24 - 2 * a22) + 9 / 8 * c4
    den = 2 * lam * (lam * (1 + k ** 2) - 2 * k)
    s1 = (1.5 * c3 * (2 * a21 * (k ** 2 - 2) - a23 * (k ** 2 + 2) - 2 * k * b21)
          - 3 / 8 * c4 * (3 * k ** 4 - 8 * k ** 2 + 8)) / den
    s2 = (1.5 * c3 * (2 * a22 * (k ** 2 - 2) + a24 * (k ** 2 + 2) + 2 * k * b22 + 5 * d21)
          + 3 / 8 * c4 * (12 - k ** 2)) / den
    return dict(gamma=g, lam=lam, k=k, a21=a21, a22=a22, a23=a23, a24=a24, b21=b21, b22=b22,
                d21=d21, a31=a31, a32=a32, b31=b31, b32=b32, d31=d31, d32=d32, s1=s1, s2=s2,
                l1=a1 + 2 * lam ** 2 * s1, l2=a2 + 2 * lam ** 2 * s2, Delta=lam ** 2 - c2)


def richardson_guess(mu: float, point: str, z0: float):
    """(s0, T) at Richardson's tau_1 = 0 with z(tau_1 = 0) = z0 > 0; None if the
    amplitude constraint l1 Ax^2 + l2 Az^2 + Delta = 0 has no real Ax there.

    Parameters
    ----------
    mu, point
        As in `richardson_coefficients`.
    z0 : float
        The crossing's z [L], > 0.

    Returns
    -------
    tuple (array (6,), float) or None
        s0 = [x0, 0, z0, 0, v_y0, 0] (synodic, nondimensional) and the period guess [TU].
    """
    C = richardson_coefficients(mu, point)
    g = C["gamma"]
    zc = z0 / g
    Az = zc
    for _ in range(30):   # fixed point: z(0) = Az (1 - 2 d21 Ax + d32 Ax^2 - d31 Az^2)
        Ax2 = -(C["Delta"] + C["l2"] * Az ** 2) / C["l1"]
        if not Ax2 > 0:
            return None
        Ax = math.sqrt(Ax2)
        f = 1 - 2 * C["d21"] * Ax + C["d32"] * Ax ** 2 - C["d31"] * Az ** 2
        if not f > 0:
            return None
        Az = zc / f
    lam, k = C["lam"], C["k"]
    nu = 1 + C["s1"] * Ax ** 2 + C["s2"] * Az ** 2       # frequency correction
    x = (C["a21"] * Ax ** 2 + C["a22"] * Az ** 2 - Ax + (C["a23"] * Ax ** 2 - C["a24"] * Az ** 2)
         + (C["a31"] * Ax ** 3 - C["a32"] * Ax * Az ** 2))
    vy = lam * nu * (k * Ax + 2 * (C["b21"] * Ax ** 2 - C["b22"] * Az ** 2)
                     + 3 * (C["b31"] * Ax ** 3 - C["b32"] * Ax * Az ** 2))
    xL = libration_point(mu, point)[0]
    s0 = np.array([xL + g * x, 0.0, z0, 0.0, g * vy, 0.0])
    if not np.all(np.isfinite(s0)):
        return None
    return s0, 2 * math.pi / (lam * nu)


# ---------------------------------------------------------------------------------------
# Differential correction and continuation
# ---------------------------------------------------------------------------------------

def _half_period(ta, s0, t_max: float):
    """Time of the next y = 0 crossing against the sign of v_y0 (the half period), or None."""
    ballistic.reset_stm(ta, s0)
    # heyoka also reports the y = 0 root at t = 0 (the other direction): skip it.
    want = ballistic.EV_Y_DOWN if s0[4] > 0 else ballistic.EV_Y_UP
    while True:
        ev = ballistic.event_index(ta.propagate_until(t_max, max_steps=ballistic.MAX_STEPS)[0])
        if ev is None:         # time limit, step limit or non-finite state: no crossing
            return None
        if ev == want and ta.time > 0.0:
            return ta.time


def correct(mu: float, s0, T_guess: float):
    """Symmetric differential correction at fixed z0. Returns (s0, T, residual) or None.

    Newton on (x0, v_y0) driving v_x and v_z at the half-period y = 0 crossing to zero
    (module docstring, step 2).

    Parameters
    ----------
    mu : float
        The CR3BP mass parameter.
    s0 : array (6,)
        The guess [x0, 0, z0, 0, v_y0, 0].
    T_guess : float
        Its period guess [TU].

    Returns
    -------
    tuple (array (6,), float, float) or None
        The best iterate, its period T [TU] and max(|v_x|, |v_z|) at the crossing; None when
        no crossing is found or the residual stays above RES_ACCEPT.
    """
    ta = ballistic.new_stm_integrator(mu)
    s = np.array(s0, float)
    best = None
    for _ in range(MAX_NEWTON):
        th = _half_period(ta, s, 0.8 * T_guess)
        if th is None:
            return None
        sf = np.array(ta.state[:6])
        res = np.array([sf[3], sf[5]])
        r = float(np.max(np.abs(res)))
        if not math.isfinite(r):
            return None
        if best is None or r < best[2]:
            best = (s.copy(), 2.0 * th, r)
        if r < RES_POLISH:
            break
        Phi = ballistic.stm_of(ta)
        a = ballistic.rhs(sf, mu)
        M = Phi[np.ix_([3, 5], [0, 4])] - np.outer(a[[3, 5]], Phi[1, [0, 4]]) / sf[4]
        try:
            d = np.linalg.solve(M, -res)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(d)) or np.max(np.abs(d)) > 0.05:   # a jump, not a fix
            break
        s[0] += d[0]
        s[4] += d[1]
        T_guess = 2.0 * th
    if best is None or best[2] > RES_ACCEPT:
        return None
    return best


def _is_halo_about(point: str, mu: float, s0, T: float) -> bool:
    """Reject a converged orbit that is not a halo about `point` (wrong side of the Moon,
    or a period far from the libration-point family's)."""
    moon_x = 1.0 - mu
    side_ok = s0[0] < moon_x if point == "L1" else s0[0] > moon_x
    lam = richardson_coefficients(mu, point)["lam"]
    return bool(side_ok and s0[4] > 0 and 0.2 < T * lam / (2 * math.pi) < 2.0)


def _solve(point: str, z0: float, mu: float, seeds, length_km: float):
    """North-branch orbit with crossing z = z0 > 0: (s0, T, residual, how) or a reason str.

    seeds: list of (z, s0, T) of orbits of the same family known to converge (disk cache)."""
    g = richardson_guess(mu, point, z0)
    if g is not None:
        out = correct(mu, *g)
        if out is not None and _is_halo_about(point, mu, out[0], out[1]):
            return (*out, "richardson")
    # continuation base: the nearest cached orbit if it is close, else the largest fraction
    # of z0 at which the analytic guess converges (whichever is nearer)
    bases = sorted(seeds, key=lambda e: abs(e[0] - z0))
    if not bases or abs(bases[0][0] - z0) > 0.25 * z0:
        for frac in (0.75, 0.5, 0.25, 0.1):
            gb = richardson_guess(mu, point, frac * z0)
            out = correct(mu, *gb) if gb is not None else None
            if out is not None and _is_halo_about(point, mu, out[0], out[1]):
                bases.append((frac * z0, out[0], out[1]))
                break
    if not bases:
        return "no Richardson guess converges, nor at a fraction of A_z"
    base = min(bases, key=lambda e: abs(e[0] - z0))
    return _continue(point, z0, mu, base, length_km)


def _continue(point: str, z_target: float, mu: float, base, length_km: float):
    step = CONTINUATION_STEP_KM / length_km
    h_min = CONTINUATION_MIN_STEP_KM / length_km
    path = [(base[0], np.array(base[1], float), base[2])]
    h = step
    res = 0.0
    while path[-1][0] != z_target:
        z1, s1, T1 = path[-1]
        direction = 1.0 if z_target > z1 else -1.0
        z_next = z_target if abs(z_target - z1) <= h else z1 + direction * h
        if len(path) >= 2:      # secant predictor in z0
            z0_, s0_, T0_ = path[-2]
            w = (z_next - z1) / (z1 - z0_)
            s_pred, T_pred = s1 + w * (s1 - s0_), T1 + w * (T1 - T0_)
        else:
            s_pred, T_pred = s1.copy(), T1
        s_pred[2] = z_next
        out = correct(mu, s_pred, T_pred)
        if out is not None and _is_halo_about(point, mu, out[0], out[1]):
            path.append((z_next, out[0], out[1]))
            res = out[2]
            h = min(step, 1.5 * h)
        else:
            h /= 2.0
            if h < h_min:
                return (f"continuation stalled at {z1 * length_km:.1f} km "
                        f"(step below {CONTINUATION_MIN_STEP_KM} km)")
    z, s, T = path[-1]
    return s, T, res, f"continuation from {base[0] * length_km:.1f} km"


# ---------------------------------------------------------------------------------------
# The orbit object
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class HaloOrbit:
    """A corrected halo orbit. Nondimensional synodic state; times in TU of `constants`.

    state0: [x, y, z, v_x, v_y, v_z] at tau_h = 0 (the reference x-z crossing, z = +-A_z).
    T_h: period. residual: |v_x|, |v_z| left at the half-period crossing.
    periodicity_error: max |s(T_h) - s(0)|, measured on construction.

    Parameters
    ----------
    point : str
        "L1" or "L2".
    branch : str
        "north" or "south".
    A_z_km : float
        The amplitude [km].
    state0 : tuple of 6 float
        The state at tau_h = 0.
    T_h : float
        The period [TU].
    constants : SystemConstants, optional
        The system (default EARTH_MOON).
    residual : float, optional
        The correction's residual.
    how : str, optional
        How it was found ("richardson", "continuation from ... km").

    Raises
    ------
    RuntimeError
        When the propagation over T_h stops early.
    """
    point: str
    branch: str
    A_z_km: float
    state0: tuple
    T_h: float
    constants: SystemConstants = EARTH_MOON
    residual: float = 0.0
    how: str = ""
    periodicity_error: float = field(init=False, default=float("nan"))
    _dense: object = field(init=False, default=None, repr=False, compare=False)
    _lock: object = field(init=False, default=None, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "state0", tuple(float(v) for v in self.state0))
        ta = ballistic.new_integrator(self.constants.mu)
        ta.time = 0.0
        ta.state[:] = self.state0
        oc, *_, c_out, _ = ta.propagate_until(self.T_h, c_output=True,
                                              max_steps=ballistic.MAX_STEPS)
        if oc != hy.taylor_outcome.time_limit:
            raise RuntimeError(f"halo propagation over T_h stopped early: {oc}")
        err = float(np.max(np.abs(np.array(ta.state) - self.state0)))
        object.__setattr__(self, "periodicity_error", err)
        object.__setattr__(self, "_dense", c_out)
        object.__setattr__(self, "_lock", threading.Lock())

    # -- geometry -------------------------------------------------------------------------
    @property
    def x0(self) -> np.ndarray:
        """state0 as an array (6,)."""
        return np.array(self.state0)

    @property
    def libration_point(self) -> np.ndarray:
        """The position of the orbit's libration point, array (3,) (synodic, nondimensional)."""
        return libration_point(self.constants.mu, self.point)

    @property
    def jacobi(self) -> float:
        """The orbit's Jacobi constant (nondimensional)."""
        return ballistic.jacobi(self.x0, self.constants.mu)

    @property
    def T_h_days(self) -> float:
        """The period [d]."""
        return self.constants.tu_to_days(self.T_h)

    def state(self, tau_h: float) -> np.ndarray:
        """State at phase tau_h [TU] (reduced mod T_h), from the dense output over one period.

        Parameters
        ----------
        tau_h : float
            The phase [TU], any finite value.

        Returns
        -------
        array (6,)
            [x, y, z, v_x, v_y, v_z], synodic, nondimensional.

        Raises
        ------
        ValueError
            For a non-finite tau_h.
        """
        t = float(tau_h)
        if not math.isfinite(t):
            raise ValueError(f"tau_h must be finite, got {tau_h!r}")
        t = t % self.T_h
        with self._lock:
            return np.array(self._dense(t))

    def states(self, tau_h) -> np.ndarray:
        """States (n, 6) at an array of phases.

        Parameters
        ----------
        tau_h : array
            Phases [TU], any finite values (flattened).

        Returns
        -------
        array (n, 6)
            The states, synodic, nondimensional.

        Raises
        ------
        ValueError
            When a phase is not finite.
        """
        t = np.asarray(tau_h, float).ravel()
        if not np.all(np.isfinite(t)):
            raise ValueError("tau_h must be finite")
        with self._lock:
            return np.array(self._dense(np.mod(t, self.T_h)))

    def state_rate(self, tau_h: float) -> np.ndarray:
        """d state / d tau_h (the ballistic right-hand side there), for NLP gradients.

        Parameters
        ----------
        tau_h : float
            The phase [TU].

        Returns
        -------
        array (6,)
            [v, a] per TU, nondimensional.
        """
        return ballistic.rhs(self.state(tau_h), self.constants.mu)

    # -- serialisation ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The orbit as plain data (the disk cache's entry; from_dict's input).

        Returns
        -------
        dict
            point, branch, A_z_km, state0, T_h [TU], residual, how and the system's mu,
            length_km, time_s, constants_name.
        """
        c = self.constants
        return dict(point=self.point, branch=self.branch, A_z_km=self.A_z_km,
                    state0=list(self.state0), T_h=self.T_h, residual=self.residual,
                    how=self.how, mu=c.mu, length_km=c.length_km, time_s=c.time_s,
                    constants_name=c.name)

    @classmethod
    def from_dict(cls, d: dict) -> "HaloOrbit":
        """A HaloOrbit from to_dict's form (re-propagated over T_h on construction).

        Parameters
        ----------
        d : dict
            to_dict's form.

        Returns
        -------
        HaloOrbit
            The orbit.
        """
        c = SystemConstants(mu=d["mu"], length_km=d["length_km"], time_s=d["time_s"],
                            name=d.get("constants_name", "custom"))
        return cls(d["point"], d["branch"], float(d["A_z_km"]), tuple(d["state0"]),
                   float(d["T_h"]), c, float(d.get("residual", 0.0)), d.get("how", ""))

    def __reduce__(self):      # pickles without the dense output (rebuilt on load)
        return (HaloOrbit.from_dict, (self.to_dict(),))


def mirror(s) -> np.ndarray:
    """x-y-plane mirror image z -> -z, v_z -> -v_z (maps north to south).

    Parameters
    ----------
    s : array (6,)
        A synodic state.

    Returns
    -------
    array (6,)
        A mirrored copy.
    """
    s = np.array(s, float)
    s[2], s[5] = -s[2], -s[5]
    return s


# ---------------------------------------------------------------------------------------
# Disk cache
# ---------------------------------------------------------------------------------------

def cache_path():
    """The disk cache's file: halos.json in $ORBIT_OPT_HALO_CACHE (default
    ~/.cache/orbit_opt/halos).

    Returns
    -------
    str or None
        The path; None when the variable is "", "off", "0" or "none" (no disk cache).
    """
    d = os.environ.get("ORBIT_OPT_HALO_CACHE",
                       os.path.join(os.path.expanduser("~"), ".cache", "orbit_opt", "halos"))
    if d.strip().lower() in ("", "off", "0", "none"):
        return None
    return os.path.join(d, "halos.json")


def _key(point, branch, A_z_km, c: SystemConstants) -> str:
    # The nondimensional orbit depends on mu and L only (not on the time unit).
    return f"{point}|{branch}|{float(A_z_km)!r}|mu={c.mu!r}|L={c.length_km!r}"


def _load_table() -> dict:
    p = cache_path()
    if p is None or not os.path.exists(p):
        return {}
    try:
        with open(p) as f:
            d = json.load(f)
        if d.get("version") != _CACHE_VERSION:
            return {}
        return dict(d.get("orbits", {}))
    except (OSError, ValueError, AttributeError):
        return {}


def _store(key: str, orbit: HaloOrbit) -> None:
    p = cache_path()
    if p is None:
        return
    try:
        os.makedirs(os.path.dirname(p), exist_ok=True)
        table = _load_table()
        table[key] = orbit.to_dict()
        tmp = f"{p}.{os.getpid()}.{threading.get_ident()}.tmp"
        with open(tmp, "w") as f:
            json.dump({"version": _CACHE_VERSION, "orbits": table}, f, indent=1)
        os.replace(tmp, p)       # atomic: readers never see a half-written table
    except OSError:             # a read-only home must not stop the numerics
        pass


def _seeds(table: dict, point: str, c: SystemConstants):
    """North-branch (z, s0, T) of cached orbits of the same family, for continuation."""
    out = []
    for e in table.values():
        try:
            if (e["point"] == point and e["mu"] == c.mu and e["length_km"] == c.length_km):
                s = np.array(e["state0"], float)
                if e["branch"] == "south":
                    s = mirror(s)
                if s.shape == (6,) and np.all(np.isfinite(s)) and s[2] > 0:
                    out.append((float(s[2]), s, float(e["T_h"])))
        except (KeyError, TypeError, ValueError):
            continue
    return out


# ---------------------------------------------------------------------------------------
# Public entry point
# ---------------------------------------------------------------------------------------

def _validate(point, A_z_km, branch, constants):
    if point not in HALO_POINTS:
        raise ValueError(f"point must be one of {HALO_POINTS}, got {point!r}")
    if branch not in BRANCHES:
        raise ValueError(f"branch must be one of {BRANCHES}, got {branch!r}")
    if not isinstance(constants, SystemConstants):
        raise ValueError(f"constants must be a SystemConstants, got {type(constants).__name__}")
    if isinstance(A_z_km, bool) or not isinstance(A_z_km, (int, float, np.floating, np.integer)):
        raise ValueError(f"A_z_km must be a number [km], got {A_z_km!r}")
    a = float(A_z_km)
    if not math.isfinite(a):
        raise ValueError(f"A_z_km must be finite, got {A_z_km!r}")
    if a <= 0:
        raise ValueError(f"A_z_km must be > 0 km, got {A_z_km!r}")
    if a >= constants.length_km:   # |z| beyond the primaries' distance: no libration orbit
        raise ValueError(f"A_z_km = {a} km has no halo solution (>= L = {constants.length_km} km)")
    return a


def halo_orbit(point: str = "L1", A_z_km: float = 8000.0, branch: str = "north",
               constants: SystemConstants = EARTH_MOON) -> HaloOrbit:
    """The halo about `point` ("L1"/"L2") whose reference x-z crossing has |z| = A_z_km,
    z > 0 for branch "north" and z < 0 for "south". Cached in process and on disk.

    Parameters
    ----------
    point : str, optional
        "L1" or "L2".
    A_z_km : float, optional
        The amplitude [km], 0 < A_z_km < the system's length unit.
    branch : str, optional
        "north" or "south".
    constants : SystemConstants, optional
        The system (default EARTH_MOON).

    Returns
    -------
    HaloOrbit
        The corrected orbit (the same object for the same request in this process).

    Raises
    ------
    ValueError
        For an invalid argument, or an A_z whose correction does not converge to a periodic
        halo about the point (the message names A_z_km).
    """
    a = _validate(point, A_z_km, branch, constants)
    return _memo(point, a, branch, constants)


@lru_cache(maxsize=256)
def _memo(point: str, A_z_km: float, branch: str, constants: SystemConstants) -> HaloOrbit:
    key = _key(point, branch, A_z_km, constants)
    table = _load_table()
    if key in table:
        try:
            d = dict(table[key])
            d.update(time_s=constants.time_s, constants_name=constants.name)
            orbit = HaloOrbit.from_dict(d)
            if (orbit.periodicity_error < PERIODICITY_ACCEPT
                    and abs(abs(orbit.state0[2]) * constants.length_km - A_z_km) < 1e-6 * A_z_km):
                return orbit
        except (KeyError, TypeError, ValueError, RuntimeError):
            pass     # recompute below
    z0 = A_z_km / constants.length_km
    out = _solve(point, z0, constants.mu, _seeds(table, point, constants), constants.length_km)
    if isinstance(out, str):
        raise ValueError(f"A_z_km = {A_z_km} km: no {point} halo found ({out})")
    s0, T, res, how = out
    if branch == "south":
        s0 = mirror(s0)
    orbit = HaloOrbit(point, branch, A_z_km, tuple(s0), T, constants, res, how)
    if not orbit.periodicity_error < PERIODICITY_ACCEPT:
        raise ValueError(f"A_z_km = {A_z_km} km: the corrected {point} halo is not periodic "
                         f"to {PERIODICITY_ACCEPT} (error {orbit.periodicity_error:.2e})")
    _store(key, orbit)
    return orbit


def clear_memory_cache() -> None:
    """Forget the in-process orbits (the disk table stays)."""
    _memo.cache_clear()
