"""Transfer problems of paper 001 section 5.5 as validated dataclasses.

Each problem maps its parametric vector chi (section 5.4.1) to the fixed boundary states of
one TPBVP: x0(chi) (departure, synodic, nondimensional), x_f(chi) (a point on the arrival
halo) and the time of flight, with their derivatives for the costate gradients of the NLP.
TOF is in TU inside chi (bounds given in days, as the paper's tables).

Every problem has chi_names, lower() and upper() (chi's bounds), boundary(chi) -> (x0, x_f,
TOF [TU]) and boundary_jacobian(chi) (their derivatives by chi), and the record entries of
cr3bp.store: departure_record(chi), arrival_record(chi) (dicts) and spec() (the "problem"
entry). Their chi is the parametric vector, array (n,), in the problem's chi_names order
(TU, rad, km/s).

  HaloToHaloProblem      chi = (TOF, tau_h1, tau_h2)                 section 5.5.3, Tables 9-10
  CircularToHaloProblem  chi = (TOF, Omega, i, theta, tau_h)         section 5.5.1, Tables 5-6
                         [+ (dv0_km_s, alpha0, delta0): the optional initial kick, section 5.4.1]

Errors are FieldError (a ValueError) whose path names the field (unknown libration point,
A_z <= 0 or without a halo solution, a radius inside the Earth, a NaN, inverted bounds). The
value types below are those of the definition's schema (cr3bp.definition), so a problem built
in Python is checked by the same declarations as one read from a file.

A bound left as None is derived from the rest of the problem (a halo phase: one period
[0, T_h] of its halo); each problem names the fields it derived in `derived`, so that
cr3bp.definition.to_definition writes back only what was given. (dataclasses.replace passes
the derived values on as given: to change a halo and re-derive, build the problem anew, or
from its definition.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, Field, TypeAdapter, ValidationError, WrapValidator

from orbit_opt.constants import R_EARTH_KM
from orbit_opt.cr3bp import halo as _halo
from orbit_opt.cr3bp.earth_moon import EARTH_MOON, SystemConstants
from orbit_opt.schema import Box, FieldError, Finite, Positive, path_of, validate
from orbit_opt.spacecraft import Spacecraft

DV0_MAX_KM_S = 5.0       # largest accepted initial kick |Delta v0| [km/s]


# ---- the value types of the definition's schema ---------------------------------------------
def _named_point(v, handler):
    try:
        return handler(v)
    except ValidationError:
        raise ValueError(f"unknown libration point {v!r}; expected one of "
                         f"{', '.join(_halo.HALO_POINTS)}") from None


def _increasing(b):
    if not b[0] < b[1]:
        raise ValueError(f"lower {b[0]} must be < upper {b[1]}")
    return b


def _kick_or_off(b):
    if tuple(b) != (0.0, 0.0) and not b[0] < b[1]:
        raise ValueError(f"lower {b[0]} must be < upper {b[1]} km/s ([0, 0]: no kick)")
    return b


# "L1" or "L2" (halo.HALO_POINTS)
LibrationPoint = Annotated[Literal[_halo.HALO_POINTS], WrapValidator(_named_point)]
# "north" (z = +A_z at the reference crossing) or "south" (halo.BRANCHES)
Branch = Literal[_halo.BRANCHES]
# [lower, upper] time of flight [d], 0 < lower < upper
TofDays = Annotated[tuple[Positive, Positive], AfterValidator(_increasing)]
# a kick magnitude [km/s] in [0, DV0_MAX_KM_S]
KickSpeed = Annotated[Finite, Field(ge=0, le=DV0_MAX_KM_S)]
# [lower, upper] kick magnitude [km/s], lower < upper, or [0, 0] = no kick
KickBounds = Annotated[tuple[KickSpeed, KickSpeed], AfterValidator(_kick_or_off)]

_ADAPTERS: dict = {}


def checked(name, kind, value):
    """value validated as the schema type `kind` (the definition's own types: Box, TofDays,
    KickBounds, ...), for the problems' fields set in Python.

    Parameters
    ----------
    name : str
        The field's name (the error's path).
    kind : type
        A schema type (pydantic).
    value : object
        The value.

    Returns
    -------
    object
        The validated value (a pair as a tuple of floats).

    Raises
    ------
    FieldError
        "<name>: <what is wrong>", path (name, ...).
    """
    entry = _ADAPTERS.get(id(kind))
    if entry is None:
        entry = _ADAPTERS[id(kind)] = (kind, TypeAdapter(kind))
    try:
        return entry[1].validate_python(value)
    except ValidationError:
        return validate(kind, value, (name,))       # the same failure, as a FieldError


def field_error(path, text: str) -> FieldError:
    """FieldError("<dotted path>: text", path).

    Parameters
    ----------
    path : tuple
        The field's path (keys and indices), e.g. ("arrival", "az_km").
    text : str
        What is wrong.

    Returns
    -------
    FieldError
        The error, to raise.
    """
    return FieldError(f"{path_of(tuple(path))}: {text}", tuple(path))


def halo_of(side: str, spec, constants):
    """spec's halo orbit, an A_z without one named at (side, "az_km").

    Parameters
    ----------
    side : str
        "departure" or "arrival".
    spec : HaloSpec
        The halo.
    constants : SystemConstants
        The CR3BP system.

    Returns
    -------
    HaloOrbit
        The orbit.

    Raises
    ------
    FieldError
        When spec is not a HaloSpec, or no halo of this A_z is found.
    """
    if not isinstance(spec, HaloSpec):
        raise field_error((side,), f"must be a HaloSpec, got {type(spec).__name__}")
    try:
        return spec.orbit(constants)
    except ValueError as exc:
        raise field_error((side, "az_km"), str(exc)) from None


def phase_bounds(problem, name: str, period: float) -> None:
    """Set problem.<name>: the given bounds checked (Box), or, left as None, one period
    [0, period] (named in problem.derived).

    Parameters
    ----------
    problem : dataclass (frozen)
        The problem being built.
    name : str
        The bound's field, e.g. "tau_h1_bounds".
    period : float
        The period the default spans [TU].
    """
    b = getattr(problem, name)
    if b is None:
        object.__setattr__(problem, "derived", problem.derived + (name,))
        b = (0.0, float(period))
    else:
        b = checked(name, Box, b)
    object.__setattr__(problem, name, b)


@dataclass(frozen=True)
class HaloSpec:
    """A halo about L1 or L2 with reference-crossing amplitude A_z (halo.py convention).

    Parameters
    ----------
    libration_point : str
        "L1" or "L2".
    az_km : float
        A_z [km], > 0: |z| at the reference x-z crossing.
    branch : str, optional
        "north" (z = +A_z there) or "south".

    Raises
    ------
    FieldError
        For an unknown point or branch, or A_z not a positive finite number.
    """
    libration_point: str
    az_km: float
    branch: str = "north"

    def __post_init__(self):
        checked("libration_point", LibrationPoint, self.libration_point)
        checked("az_km", Positive, self.az_km)
        checked("branch", Branch, self.branch)

    def orbit(self, constants: SystemConstants = EARTH_MOON):
        """The corrected halo orbit (halo.halo_orbit, cached).

        Parameters
        ----------
        constants : SystemConstants, optional
            The CR3BP system (default EARTH_MOON).

        Returns
        -------
        HaloOrbit
            The orbit (nondimensional synodic state, period T_h [TU]).

        Raises
        ------
        ValueError
            When no halo of this A_z is found ("no L1 halo of A_z = ... km (...)").
        """
        try:
            return _halo.halo_orbit(self.libration_point, float(self.az_km), self.branch,
                                    constants)
        except ValueError as e:
            raise ValueError(f"no {self.libration_point} halo of A_z = {self.az_km} km "
                             f"({e})") from None


def check_spacecraft(sc):
    """Require a spacecraft.Spacecraft (m0 kg, T_max N, Isp s).

    Parameters
    ----------
    sc : object
        The value to check.

    Raises
    ------
    FieldError
        When sc is not a Spacecraft.
    """
    if not isinstance(sc, Spacecraft):
        raise field_error(("spacecraft",), f"must be a Spacecraft, got {type(sc).__name__}")


class ToHalo:
    """What every CR3BP problem that ends on a halo shares: the arrival orbit, the speed
    unit, and whether the departure carries a kick (dv0_bounds_km_s upper > 0; a problem
    without that field has none: a halo departure, section 5.4.1).
    """

    @property
    def halo2(self):
        """The arrival halo orbit (HaloOrbit of `arrival`)."""
        return self.arrival.orbit(self.constants)

    @property
    def km_s_to_vu(self) -> float:
        """1 km/s in L/TU."""
        return self.constants.time_s / self.constants.length_km

    @property
    def kick(self) -> bool:
        """Whether the departure has the optional initial kick (dv0_bounds_km_s upper > 0)."""
        return getattr(self, "dv0_bounds_km_s", (0.0, 0.0))[1] > 0.0

    def periods(self) -> np.ndarray:
        """Per chi component, the period of a phase (a time on a halo orbit [TU], an angle of
        the departure orbit [rad]) whose bounds span a whole period, else NaN: chi and
        chi + period are the same transfer, so the NLP may cross such a bound (nlp.py).

        Returns
        -------
        array (n,)
            Period per chi component, in chi units, or NaN.
        """
        per = np.asarray(self._phase_periods(), float)
        span = self.upper() - self.lower()
        full = np.isfinite(per) & (span >= per * (1.0 - 1e-12))
        return np.where(full, per, np.nan)

    def _phase_periods(self) -> list:
        return [math.nan] * len(self.chi_names)

class CurveToHaloChi(ToHalo):
    """chi = (TOF [TU], tau on the departure curve [TU], tau_h on the arrival halo [TU]), for
    departures that are a curve in time (a halo orbit, the spiral). A subclass gives
    `_departure_curve()` (an object with state(t) and its t-derivative) and the bound
    attributes named in `_chi_bounds`.
    """
    _chi_bounds = ("tau_h1_bounds", "tau_h2_bounds")

    def _departure_curve(self):
        raise NotImplementedError

    def _departure_rate(self, t):
        return self._departure_curve().state_rate(t)

    def _phase_periods(self):
        # a halo departure is periodic in tau (HaloOrbit.state takes tau mod T_h); a spiral
        # is not
        dep = getattr(self._departure_curve(), "T_h", math.nan)
        return [math.nan, dep, self.halo2.T_h] + [math.nan] * (len(self.chi_names) - 3)

    def lower(self):
        """Lower bounds of chi (section 5.4.1).

        Returns
        -------
        array (3,)
            [TOF [TU], tau on the departure curve [TU], tau_h [TU]].
        """
        dep, arr = (getattr(self, n) for n in self._chi_bounds)
        return np.array([self.constants.days_to_tu(self.tof_days[0]), dep[0], arr[0]])

    def upper(self):
        """Upper bounds of chi, as `lower` (section 5.4.1)."""
        dep, arr = (getattr(self, n) for n in self._chi_bounds)
        return np.array([self.constants.days_to_tu(self.tof_days[1]), dep[1], arr[1]])

    def boundary(self, chi):
        """The fixed boundary states of the TPBVP at chi: x0(chi), x_f(chi) and the TOF.

        Parameters
        ----------
        chi : array (3,)
            (TOF [TU], tau [TU], tau_h [TU]), in chi_names order.

        Returns
        -------
        x0 : array (6,) or (7,)
            The departure state (synodic, nondimensional; [r, v, m] with m in m0 units for a
            departure whose mass varies, the spiral).
        xf : array (6,)
            The arrival halo point.
        tof : float
            Time of flight [TU].
        """
        tof, t1, t2 = (float(v) for v in chi)
        return self._departure_curve().state(t1), self.halo2.state(t2), tof

    def boundary_jacobian(self, chi):
        """(dx0/dchi (len x0, 3), dxf/dchi (6, 3), dtof/dchi (3,)).

        Parameters
        ----------
        chi : array (3,)
            The point, as in `boundary`.

        Returns
        -------
        d0 : array (len x0, 3)
            dx0/dchi: the departure curve's rate in the tau column.
        df : array (6, 3)
            dxf/dchi: the halo's rate in the tau_h column.
        dt : array (3,)
            dTOF/dchi = [1, 0, 0].
        """
        tof, t1, t2 = (float(v) for v in chi)
        rate = np.asarray(self._departure_rate(t1), float)
        d0 = np.zeros((len(rate), 3))
        df = np.zeros((6, 3))
        d0[:, 1] = rate
        df[:, 2] = self.halo2.state_rate(t2)
        return d0, df, np.array([1.0, 0.0, 0.0])

@dataclass(frozen=True)
class HaloToHaloProblem(CurveToHaloChi):
    """Section 5.5.3: departure from a point of one halo (tau_h1), rendezvous with a point
    of another (tau_h2). Default: the paper's L1 -> L2, A_z = 8000 km, 1000 kg, 0.5 N, 3000 s,
    TOF in [5, 35] d, tau bounds [0, T_h] (Table 9).

    chi = (tof [TU], tau_h1 [TU], tau_h2 [TU]).

    Parameters
    ----------
    name : str, optional
        The problem's name.
    spacecraft : Spacecraft, optional
        m0 [kg], T_max [N], Isp [s]; the default in the summary.
    departure, arrival : HaloSpec, optional
        The two halos.
    tof_days : tuple (float, float), optional
        TOF bounds [d], lower > 0.
    tau_h1_bounds, tau_h2_bounds : tuple (float, float) or None, optional
        Phase bounds [TU]; None: derived, the whole period [0, T_h] of that halo.
    constants : SystemConstants, optional
        The CR3BP system (default EARTH_MOON).

    Attributes
    ----------
    derived : tuple of str
        The bounds that were None and are derived (set by the constructor).

    Raises
    ------
    FieldError
        For an invalid field, or a halo that has no solution ((side, "az_km")).
    """
    name: str = "l1halo-l2halo"
    spacecraft: Spacecraft = Spacecraft(1000.0, 0.5, 3000.0)
    departure: HaloSpec = HaloSpec("L1", 8000.0)
    arrival: HaloSpec = HaloSpec("L2", 8000.0)
    tof_days: tuple = (5.0, 35.0)
    tau_h1_bounds: tuple | None = None
    tau_h2_bounds: tuple | None = None
    constants: SystemConstants = EARTH_MOON
    chi_names: tuple = field(default=("tof", "tau_h1", "tau_h2"), init=False)
    derived: tuple = field(default=(), init=False, compare=False, repr=False)

    def __post_init__(self):
        check_spacecraft(self.spacecraft)
        object.__setattr__(self, "tof_days", checked("tof_days", TofDays, self.tof_days))
        h1 = halo_of("departure", self.departure, self.constants)
        h2 = halo_of("arrival", self.arrival, self.constants)
        phase_bounds(self, "tau_h1_bounds", h1.T_h)
        phase_bounds(self, "tau_h2_bounds", h2.T_h)

    @property
    def halo1(self):
        """The departure halo orbit (HaloOrbit of `departure`)."""
        return self.departure.orbit(self.constants)

    act_origin = (0.0, 0.0, 0.0)

    def _departure_curve(self):
        return self.halo1

    def departure_record(self, chi):
        """The record's "departure" entry at chi (cr3bp.store format).

        Parameters
        ----------
        chi : array (3,)
            The point (module docstring); chi[1] = tau_h1 is the departure phase.

        Returns
        -------
        dict
            type "halo", the halo's point, A_z [km], branch, state0, period [TU], tau_h [TU] and
            the departure state.
        """
        t1 = float(chi[1])
        h = self.halo1
        return dict(type="halo", libration_point=self.departure.libration_point,
                    az_km=float(self.departure.az_km), branch=self.departure.branch,
                    halo_state0=list(map(float, h.state0)), halo_period=float(h.T_h),
                    tau_h=t1, state=list(map(float, h.state(t1))))

    def arrival_record(self, chi):
        """The record's "arrival" entry at chi (module docstring): halo_arrival_record's dict
        at tau_h2 = chi[2]."""
        return halo_arrival_record(self.arrival, self.halo2, float(chi[2]))

    def spec(self):
        """The record's "problem" entry (module docstring): name, tof_days [d], tau_h1_bounds
        and tau_h2_bounds [TU]."""
        return dict(name=self.name, tof_days=list(self.tof_days),
                    tau_h1_bounds=list(self.tau_h1_bounds),
                    tau_h2_bounds=list(self.tau_h2_bounds))

def halo_arrival_record(spec: HaloSpec, h, tau):
    """The record entry of a halo point (departure or arrival).

    Parameters
    ----------
    spec : HaloSpec
        The halo's definition.
    h : HaloOrbit
        The orbit.
    tau : float
        The point's phase [TU].

    Returns
    -------
    dict
        type "halo", libration_point, az_km [km], branch, halo_state0, halo_period [TU],
        tau_h [TU] and the state there (synodic, nondimensional).
    """
    return dict(type="halo", libration_point=spec.libration_point, az_km=float(spec.az_km),
                branch=spec.branch, halo_state0=list(map(float, h.state0)),
                halo_period=float(h.T_h), tau_h=float(tau),
                state=list(map(float, h.state(tau))))

def _circular_frame(Omega, inc, theta):
    """(u_r radial, u_t along the circular velocity, u_h orbit normal) in the geocentric
    inertial frame (synodic axes at t0)."""
    cO, sO, ci, si, ct, st = (math.cos(Omega), math.sin(Omega), math.cos(inc), math.sin(inc),
                              math.cos(theta), math.sin(theta))
    u_r = np.array([cO * ct - sO * st * ci, sO * ct + cO * st * ci, st * si])
    u_t = np.array([-cO * st - sO * ct * ci, -sO * st + cO * ct * ci, ct * si])
    return u_r, u_t, np.cross(u_r, u_t)

def kick_direction(Omega, inc, theta, alpha0, delta0):
    """Unit vector u_(alpha, delta) of the initial impulse (section 5.4.1) in the local frame
    of the circular orbit: alpha0 [rad] in the orbit plane from the velocity u_t toward the
    radial u_r, delta0 [rad] out of the plane toward the orbit normal u_h = u_r x u_t:
        u = cos(delta0) (cos(alpha0) u_t + sin(alpha0) u_r) + sin(delta0) u_h.
    (alpha0, delta0) = (0, 0) is a prograde (tangential) kick.

    Parameters
    ----------
    Omega, inc, theta : float
        The circular orbit's node, inclination and argument of latitude [rad].
    alpha0, delta0 : float
        The kick's in-plane and out-of-plane angles [rad].

    Returns
    -------
    array (3,)
        u, in the geocentric inertial frame (synodic axes at t0).
    """
    u_r, u_t, u_h = _circular_frame(Omega, inc, theta)
    cd = math.cos(delta0)
    return cd * (math.cos(alpha0) * u_t + math.sin(alpha0) * u_r) + math.sin(delta0) * u_h

def circular_state(r0_lu, Omega, inc, theta, mu, dv0_vu=0.0, alpha0=0.0, delta0=0.0):
    """Synodic state (6) on a geocentric circular orbit of radius r0 [L] with node Omega,
    inclination inc and argument of latitude theta, measured in the Earth-centred inertial
    frame that coincides with the synodic axes at t0 (x toward the Moon, z the Moon's orbit
    normal). Velocity: v_synodic = v_inertial - z x r_geocentric (unit angular rate).
    dv0_vu [L/TU] > 0 adds the impulse dv0_vu kick_direction(...) to the velocity (the same
    vector in both frames at t0: the position is unchanged by it).

    Parameters
    ----------
    r0_lu : float
        Orbit radius [L].
    Omega, inc, theta : float
        Node, inclination, argument of latitude [rad].
    mu : float
        The CR3BP mass parameter (the Earth's GM is 1 - mu).
    dv0_vu : float, optional
        Kick magnitude [L/TU] (0: none).
    alpha0, delta0 : float, optional
        Kick angles [rad] (kick_direction).

    Returns
    -------
    array (6,)
        [r, v] in the synodic frame, nondimensional (barycentric: the Earth at x = -mu).
    """
    u_r, u_t, _ = _circular_frame(Omega, inc, theta)
    r = r0_lu * u_r
    v = math.sqrt((1.0 - mu) / r0_lu) * u_t
    if dv0_vu:
        v = v + dv0_vu * kick_direction(Omega, inc, theta, alpha0, delta0)
    v_syn = v - np.array([-r[1], r[0], 0.0])
    return np.concatenate([r + np.array([-mu, 0.0, 0.0]), v_syn])

def circular_state_jacobian(r0_lu, Omega, inc, theta, mu, *kick, h=1e-6):
    """d state / d (Omega, inc, theta[, dv0_vu, alpha0, delta0]) (6, 3 or 6), central
    differences of the closed form; `kick` = (dv0_vu, alpha0, delta0) or nothing.

    Parameters
    ----------
    r0_lu, Omega, inc, theta, mu : float
        As in `circular_state` ([L], [rad], the CR3BP mass parameter).
    *kick : float
        (dv0_vu [L/TU], alpha0 [rad], delta0 [rad]), or nothing.
    h : float, optional
        The difference step (rad, or L/TU for dv0).

    Returns
    -------
    array (6, 3) or (6, 6)
        d state / d (angles [, kick]), per rad or per L/TU.
    """
    base = [Omega, inc, theta, *kick]
    out = np.zeros((6, len(base)))
    for j in range(len(base)):
        p, m = list(base), list(base)
        p[j] += h
        m[j] -= h
        out[:, j] = (circular_state(r0_lu, *p[:3], mu, *p[3:])
                     - circular_state(r0_lu, *m[:3], mu, *m[3:])) / (2 * h)
    return out

@dataclass(frozen=True)
class CircularToHaloProblem(ToHalo):
    """Section 5.5.1: geocentric circular orbit r0 (Omega, i, theta free) -> halo (tau_h).
    Default: r0 = 125 000 km, 1500 kg, 0.33 N, 3800 s, L1 8000 km, TOF [30, 50] d.

    Optional initial kick Delta v0 (section 5.4.1), off by default: dv0_bounds_km_s = (lo, hi)
    with hi > 0 appends chi_(Delta v) = dv0_km_s [km/s] in [lo, hi] and u_(alpha, delta) =
    (alpha0 in [-pi, pi], delta0 in [-pi/2, pi/2]) [rad] (kick_direction's local frame) to
    chi; x0 is the circular state plus the impulse. The impulse is free: it costs no
    propellant of the low-thrust system (m(t0) = m0), as a launcher's upper stage or the
    chemical part of a hybrid system would give it, the paper's view; so m_f is that of the
    low-thrust leg alone.

    chi = (tof [TU], Omega [rad], i [rad], theta [rad], tau_h [TU] [, dv0_km_s [km/s],
    alpha0 [rad], delta0 [rad]]).

    Parameters
    ----------
    name : str, optional
        The problem's name.
    spacecraft : Spacecraft, optional
        m0 [kg], T_max [N], Isp [s].
    r0_km : float, optional
        The circular orbit's radius [km], above the Earth's surface and below the Earth-Moon
        distance.
    arrival : HaloSpec, optional
        The arrival halo.
    tof_days : tuple (float, float), optional
        TOF bounds [d], lower > 0.
    omega_bounds, inc_bounds, theta_bounds : tuple (float, float), optional
        Bounds of Omega, i, theta [rad].
    tau_h_bounds : tuple (float, float) or None, optional
        Phase bounds on the halo [TU]; None: derived, one period [0, T_h] of the arrival halo.
    constants : SystemConstants, optional
        The CR3BP system (default EARTH_MOON).
    dv0_bounds_km_s : tuple (float, float), optional
        Kick-magnitude bounds [km/s]; (0, 0): no kick.

    Attributes
    ----------
    derived : tuple of str
        The bounds that were None and are derived (set by the constructor).

    Raises
    ------
    FieldError
        For an invalid field (named), or a halo that has no solution.
    """
    name: str = "circular-l1halo"
    spacecraft: Spacecraft = Spacecraft(1500.0, 0.33, 3800.0)
    r0_km: float = 125000.0
    arrival: HaloSpec = HaloSpec("L1", 8000.0)
    tof_days: tuple = (30.0, 50.0)
    omega_bounds: tuple = (0.0, 2.0 * math.pi)
    inc_bounds: tuple = (-math.pi / 2, math.pi / 2)
    theta_bounds: tuple = (0.0, 2.0 * math.pi)
    tau_h_bounds: tuple | None = None
    constants: SystemConstants = EARTH_MOON
    dv0_bounds_km_s: tuple = (0.0, 0.0)
    chi_names: tuple = field(default=("tof", "Omega", "i", "theta", "tau_h"), init=False)
    derived: tuple = field(default=(), init=False, compare=False, repr=False)

    def __post_init__(self):
        check_spacecraft(self.spacecraft)
        r0 = checked("r0_km", Positive, self.r0_km)
        if r0 <= R_EARTH_KM:
            raise field_error(("r0_km",), f"{r0} km is inside the Earth (radius {R_EARTH_KM} "
                                          f"km)")
        if r0 >= self.constants.length_km:
            raise field_error(("r0_km",), f"{r0} km must be below the Earth-Moon distance "
                                          f"{self.constants.length_km} km")
        object.__setattr__(self, "tof_days", checked("tof_days", TofDays, self.tof_days))
        for n in ("omega_bounds", "inc_bounds", "theta_bounds"):
            object.__setattr__(self, n, checked(n, Box, getattr(self, n)))
        object.__setattr__(self, "dv0_bounds_km_s",
                           checked("dv0_bounds_km_s", KickBounds, self.dv0_bounds_km_s))
        phase_bounds(self, "tau_h_bounds", halo_of("arrival", self.arrival, self.constants).T_h)
        if self.kick:
            object.__setattr__(self, "chi_names",
                               ("tof", "Omega", "i", "theta", "tau_h", "dv0_km_s", "alpha0",
                                "delta0"))

    def _departure_args(self, chi):
        """(Omega, i, theta[, dv0 L/TU, alpha0, delta0]) of circular_state from chi."""
        a = [float(v) for v in chi[1:4]]
        if self.kick:
            a += [float(chi[5]) * self.km_s_to_vu, float(chi[6]), float(chi[7])]
        return a

    @property
    def act_origin(self):
        """The ACT frame's origin: the Earth, (-mu, 0, 0)."""
        return (-self.constants.mu, 0.0, 0.0)

    @property
    def r0_lu(self):
        """The circular orbit's radius [L]."""
        return self.r0_km / self.constants.length_km

    def _bounds_at(self, k):
        c = self.constants
        b = [c.days_to_tu(self.tof_days[k]), self.omega_bounds[k], self.inc_bounds[k],
             self.theta_bounds[k], self.tau_h_bounds[k]]
        if self.kick:
            b += [self.dv0_bounds_km_s[k], (-math.pi, math.pi)[k],
                  (-math.pi / 2, math.pi / 2)[k]]
        return np.array(b)

    def _phase_periods(self):
        # (TOF, Omega, i, theta, tau_h [, dv0, alpha0, delta0])
        return [math.nan, 2 * math.pi, math.nan, 2 * math.pi, self.halo2.T_h] + \
            [math.nan] * (len(self.chi_names) - 5)

    def lower(self):
        """Lower bounds of chi, in chi_names order (TU, rad, km/s).

        Returns
        -------
        array (5,) or (8,)
            The bounds (with the kick: dv0 lower [km/s], -pi, -pi/2 appended).
        """
        return self._bounds_at(0)

    def upper(self):
        """Upper bounds of chi, as `lower` (with the kick: dv0 upper [km/s], pi, pi/2 appended)."""
        return self._bounds_at(1)

    def boundary(self, chi):
        """The fixed boundary states of the TPBVP at chi.

        Parameters
        ----------
        chi : array (5,) or (8,)
            The point, in chi_names order (class docstring).

        Returns
        -------
        x0 : array (6,)
            The circular state (plus the kick), synodic, nondimensional.
        xf : array (6,)
            The halo point at tau_h.
        tof : float
            Time of flight [TU].
        """
        a = self._departure_args(chi)
        return (circular_state(self.r0_lu, *a[:3], self.constants.mu, *a[3:]),
                self.halo2.state(float(chi[4])), float(chi[0]))

    def boundary_jacobian(self, chi):
        """(dx0/dchi (6, n), dxf/dchi (6, n), dtof/dchi (n,)), n = len(chi_names); the
        dv0 column per km/s.

        Parameters
        ----------
        chi : array (n,)
            The point, as in `boundary`.

        Returns
        -------
        d0 : array (6, n)
            dx0/dchi (angles by central differences of circular_state).
        df : array (6, n)
            dxf/dchi (the halo's rate in the tau_h column).
        dt : array (n,)
            dTOF/dchi.
        """
        n = len(self.chi_names)
        a = self._departure_args(chi)
        d0, df, dt = np.zeros((6, n)), np.zeros((6, n)), np.zeros(n)
        j = circular_state_jacobian(self.r0_lu, *a[:3], self.constants.mu, *a[3:])
        d0[:, 1:4] = j[:, :3]
        if self.kick:
            d0[:, 5:8] = j[:, 3:] * np.array([self.km_s_to_vu, 1.0, 1.0])
        df[:, 4] = self.halo2.state_rate(float(chi[4]))
        dt[0] = 1.0
        return d0, df, dt

    def departure_record(self, chi):
        """The record's "departure" entry at chi (cr3bp.store format).

        Parameters
        ----------
        chi : array (n,)
            The point, as in `boundary`; with the kick, chi[5:8] goes in the entry.

        Returns
        -------
        dict
            type "circular", r0_km, Omega, i, theta [rad], the state; with the kick also dv0_km_s,
            its direction (alpha0, delta0, unit vector) and the unkicked circular_state.
        """
        a = self._departure_args(chi)
        O, i, th = a[:3]
        mu = self.constants.mu
        rec = dict(type="circular", r0_km=float(self.r0_km), Omega=O, i=i, theta=th,
                   frame="geocentric inertial = synodic axes at t0",
                   state=list(map(float, circular_state(self.r0_lu, *a[:3], mu, *a[3:]))))
        if self.kick:
            al, de = a[4:]
            rec.update(dv0_km_s=float(chi[5]), dv0_direction=dict(
                alpha0=al, delta0=de,
                unit=list(map(float, kick_direction(O, i, th, al, de))),
                frame="u = cos(delta0) (cos(alpha0) u_t + sin(alpha0) u_r) + sin(delta0) u_h; "
                      "u_t circular velocity, u_r radial, u_h = u_r x u_t (inertial axes)"),
                circular_state=list(map(float, circular_state(self.r0_lu, O, i, th, mu))),
                propellant="none (impulse given by the launcher / a hybrid system)")
        return rec

    def arrival_record(self, chi):
        """The record's "arrival" entry at chi (as in `boundary`): halo_arrival_record's dict
        at tau_h = chi[4]."""
        return halo_arrival_record(self.arrival, self.halo2, float(chi[4]))

    def spec(self):
        """The record's "problem" entry (module docstring): name, r0_km, tof_days [d], omega,
        inc, theta bounds [rad], tau_h_bounds [TU] and, with the kick on, dv0_bounds_km_s."""
        return dict(name=self.name, r0_km=self.r0_km, tof_days=list(self.tof_days),
                    omega_bounds=list(self.omega_bounds), inc_bounds=list(self.inc_bounds),
                    theta_bounds=list(self.theta_bounds), tau_h_bounds=list(self.tau_h_bounds),
                    **self.kick_fields())

    def kick_fields(self):
        """{"dv0_bounds_km_s": [lo, hi]} with the kick on, {} without (records unchanged)."""
        return dict(dv0_bounds_km_s=list(self.dv0_bounds_km_s)) if self.kick else {}
