"""Paper 001 section 5.5.2: GTO -> tangential spiral -> fuel-optimal leg -> halo (tau_h).

  GtoToHaloProblem   chi = (TOF [TU], tau_s [TU], tau_h [TU])             Tables 7-8

Step (1), once per problem: the GTO orientation omega [rad] (synodic x axis to apsidal line,
Earth-Moon plane, prograde, Delta v0 = 0) maximising the spiral's energy after tau_max TU of
tangential maximum thrust (omega_search.py), unless omega is given. The spiral starts at the
GTO perigee with m = m0. Step (2): the leg from the spiral point at tau_s (mass
m0 (1 - T_max tau_s / c)) to the halo point at tau_h, fuel-optimal over TOF.

Defaults (the paper's): perigee altitude 400 km over R_E = 6378.137 km, apogee radius
42 164 km (GEO radius; the paper does not print it; Mingotti et al. 2011 use a standard GTO),
1000 kg, 0.5 N, 3000 s, L1 A_z = 8000 km, TOF [10, 35] d, tau_s [0, tau_max], tau_max 18.39 TU
(Table 7's tau_s upper bound), energy "kepler" (geocentric two-body energy).

x0(chi) is [r, v, m] (7; m in m0 units), so LegSolver starts the leg lighter and the NLP's
costate gradient adds the departure-mass term (nlp.ChiEvaluator.costate_gradient).

Optional initial impulse Delta v0 (sections 5.4.1-5.4.2, chi0 = [omega; Delta v;
u_(alpha, delta)]), off by default: dv0_bounds_km_s = (lo, hi) with hi > 0 makes step (1)
search (omega, dv0 in [lo, hi] km/s, alpha0 in [-pi, pi], delta0 in [-pi/2, pi/2]) jointly
(omega_search.search_departure), the kick applied at the GTO perigee in its local frame
(spiral.gto_kick_direction: alpha0 in the plane from the perigee velocity toward the radial,
delta0 out of the plane). The chosen kick is part of the departure (fixed for the NLP, as
omega; chi is still (TOF, tau_s, tau_h)); the spiral starts from the perigee state plus the
kick with m = m0: the impulse costs no low-thrust propellant (a launcher / the chemical part
of a hybrid system), as for CircularToHaloProblem. dv0_kick = (dv0_km_s, alpha0, delta0)
gives the kick instead of searching it (omega searched alone then, with that kick, if it is
None). Not searched: the GTO true anomaly theta of the paper's chi0 (the kick is always at
perigee, theta = 0).

The kick in chi (dv0_in_chi = True, with the kick on; off by default): chi = (TOF, tau_s,
tau_h, dv0_km_s, alpha0, delta0), the kick's bounds those of CircularToHaloProblem
(dv0_bounds_km_s, [-pi, pi], [-pi/2, pi/2]), so the NLP moves the kick with the leg's
costate gradient (no step-(1) kick search: omega is the no-kick step (1)'s, or the given one;
the joint (omega, kick) energy search picks a spiral that is a worse start for the leg,
docs/research-log/cr3bp-halo.md). x0(chi) = the spiral's state at tau_s from the perigee
state plus kick(chi) (spiral.end_state, cached per (kick, tau_s)); d x0 / d kick by central
differences of that propagation, the mass row independent of the kick.

omega in chi (omega_in_chi = True; off by default, the paper fixes omega after step 1):
chi gains omega [rad] as its last component, within omega_bounds (default [0, 2 pi], then
periodic), so the global stage and the NLP choose the GTO orientation for the spiral that
is actually flown (tau_s) and the leg after it, instead of step (1)'s energy after tau_max.
No step (1) then (omega given conflicts; a kick must be in chi or given). x0(chi) as in the
kick-in-chi mode, d x0 / d omega by central differences (OMEGA_FD_STEP).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from orbit_opt.cr3bp import omega_search, spiral
from orbit_opt.cr3bp.earth_moon import EARTH_MOON, SystemConstants
from orbit_opt.cr3bp.problem import (
    R_EARTH_KM,
    CurveToHaloChi,
    HaloSpec,
    KickBounds,
    KickSpeed,
    TofDays,
    check_spacecraft,
    checked,
    field_error,
    halo_arrival_record,
    halo_of,
    phase_bounds,
)
from orbit_opt.cr3bp.segmented_leg import MultipleShootingLegSolver
from orbit_opt.schema import Bool, Box, Finite, Int, Positive
from orbit_opt.spacecraft import Spacecraft

# ---- the value types of the GTO departure (cr3bp.definition's schema) -----------------------
# the GTO orientation [rad] in [0, 2 pi]
GtoOmega = Annotated[Finite, Field(ge=0, le=2 * math.pi)]
# the omega search's objective (spiral.ENERGIES)
Energy = Literal[tuple(spiral.ENERGIES)]
# multiple-shooting segments of the leg
Segments = Annotated[Int, Field(ge=1, le=32)]
# a given perigee kick (dv0 [km/s], alpha0 [rad] in [-pi, pi], delta0 [rad] in [-pi/2, pi/2])
GivenKick = tuple[KickSpeed, Annotated[Finite, Field(ge=-math.pi, le=math.pi)],
                  Annotated[Finite, Field(ge=-math.pi / 2, le=math.pi / 2)]]

GEO_RADIUS_KM = 42164.0
OMEGA_BOUNDS = (0.0, 2.0 * math.pi)     # omega's default bounds in chi [rad]: one period
TAU_MAX_TABLE7 = 18.39


@lru_cache(maxsize=16)
def _omega(rp_lu, ra_lu, tau_max, mu, T, c, energy, seed):
    r = omega_search.search_omega(rp_lu, ra_lu, tau_max, mu, T, c,
                                  omega_search.OmegaSearchOptions(energy=energy, seed=seed))
    return r.omega, r.energy, r.evaluations, r.wall_s


@lru_cache(maxsize=16)
def _departure(rp_lu, ra_lu, tau_max, mu, T, c, energy, seed, dv0_bounds_vu, omega):
    """Step (1) with the kick: omega_search.search_departure (cached per process); the
    no-kick omega search (the same cached one as without a kick) seeds it."""
    no_kick = None
    if omega is None:
        no_kick = _omega(rp_lu, ra_lu, tau_max, mu, T, c, energy, seed)[:2]
    r = omega_search.search_departure(
        rp_lu, ra_lu, tau_max, mu, T, c, dv0_bounds_vu,
        omega_search.KickSearchOptions(energy=energy, seed=seed), omega=omega, no_kick=no_kick)
    r.samples = None        # not kept in the cache
    return r


@lru_cache(maxsize=16)
def _omega_with_kick(rp_lu, ra_lu, tau_max, mu, T, c, energy, seed, kick_vu):
    """omega maximising the end energy with a given kick (dv0 L/TU, alpha0, delta0)."""
    r = omega_search.search_omega(rp_lu, ra_lu, tau_max, mu, T, c,
                                  omega_search.OmegaSearchOptions(energy=energy, seed=seed),
                                  kick_vu=kick_vu)
    return r.omega, r.energy, r.evaluations, r.wall_s


@lru_cache(maxsize=16)
def _spiral(state0, duration, mu, T, c):
    return spiral.propagate(np.array(state0), duration, mu, T, c)


@lru_cache(maxsize=512)
def kicked_x0(rp_lu, ra_lu, omega, mu, T, c, kick_vu, tau_s):
    """[r, v, m] (7) at tau_s on the spiral from the perigee state plus kick_vu (dv0 L/TU,
    alpha0, delta0), m(0) = 1 (the kick-in-chi mode; no dense output kept).

    Parameters
    ----------
    rp_lu, ra_lu : float
        GTO perigee and apogee radii [L].
    omega : float
        GTO orientation [rad].
    mu : float
        The CR3BP mass parameter.
    T : float
        T_max [m0 L/TU^2].
    c : float
        Isp g0 [L/TU].
    kick_vu : tuple of 3 float
        (dv0 [L/TU], alpha0 [rad], delta0 [rad]).
    tau_s : float
        Spiral duration [TU].

    Returns
    -------
    array (7,)
        [r, v] (synodic, nondimensional) and m in m0 units (cached; callers copy it).
    """
    s0 = spiral.gto_start_state(rp_lu, ra_lu, omega, mu, *kick_vu)
    if tau_s == 0.0:
        return np.concatenate([s0, [1.0]])
    return spiral.end_state(s0, tau_s, mu, T, c)


def _flag(name: str, value) -> bool:
    """A true/false field (numpy's bool too, as dataclasses.replace may pass it)."""
    return bool(value) if isinstance(value, np.bool_) else checked(name, Bool, value)


KICK_FD_STEPS = (1e-8, 1e-6, 1e-6)      # central-difference steps: dv0 [L/TU], alpha0, delta0
# omega's central-difference step [rad]: the spiral end moves linearly in omega up to 1e-4 rad
# (0.13 km per 1e-6 rad); at the stored solution the costate gradient from it agreed with
# differences of m_f to 2e-6 relative (docs/research-log/cr3bp-halo.md)
OMEGA_FD_STEP = 1e-7


@dataclass(frozen=True)
class GtoToHaloProblem(CurveToHaloChi):
    """Section 5.5.2: GTO -> tangential spiral -> fuel-optimal leg -> halo (module docstring).

    chi (every method's `chi`: array (3,) to (7,), in chi_names order) = (tof [TU], tau_s [TU],
    tau_h [TU]) [+ (dv0_km_s [km/s], alpha0 [rad], delta0 [rad]) with dv0_in_chi].

    Parameters
    ----------
    name : str, optional
        The problem's name.
    spacecraft : Spacecraft, optional
        m0 [kg], T_max [N], Isp [s] (default 1000 kg, 0.5 N, 3000 s).
    perigee_altitude_km : float, optional
        GTO perigee altitude over R_E [km], > 0.
    apogee_radius_km : float, optional
        GTO apogee radius [km] (default GEO_RADIUS_KM), above the perigee radius and below
        the Earth-Moon distance.
    omega : float or None, optional
        GTO orientation [rad] in [0, 2 pi]; None: searched (step 1).
    tau_max : float, optional
        Spiral length of the omega search [TU] (default Table 7's 18.39 TU); the spiral must
        not burn the whole mass.
    energy : str, optional
        The omega search's objective: "kepler" (geocentric two-body energy) or "jacobi".
    omega_seed : int, optional
        Seed of the omega search.
    arrival : HaloSpec, optional
        The arrival halo.
    tof_days : tuple (float, float), optional
        TOF bounds [d], lower > 0.
    tau_s_bounds : tuple (float, float) or None, optional
        Spiral-time bounds [TU] within [0, tau_max]; None: [0, tau_max].
    tau_h_bounds : tuple (float, float) or None, optional
        Halo phase bounds [TU]; None: [0, T_h].
    segments : int, optional
        Multiple-shooting segments of the leg (1-32).
    constants : SystemConstants, optional
        The CR3BP system (default EARTH_MOON).
    dv0_bounds_km_s : tuple (float, float), optional
        Initial kick magnitude bounds [km/s]; (0, 0): no kick.
    dv0_kick : tuple of 3 float or None, optional
        A given kick (dv0_km_s, alpha0 [rad], delta0 [rad]); None: searched (kick on).
    dv0_in_chi : bool, optional
        The kick in chi, optimised by the NLP (kick on only).
    omega_in_chi : bool, optional
        omega in chi (last), searched by the global stage and the NLP; no step (1).
    omega_bounds : tuple (float, float), optional
        omega's bounds [rad] with omega_in_chi (default [0, 2 pi]: periodic).

    Attributes
    ----------
    derived : tuple of str
        The bounds that were None and are derived (set by the constructor): tau_s_bounds
        [0, tau_max], tau_h_bounds [0, T_h] of the arrival halo.

    Raises
    ------
    FieldError
        For an invalid field (named by its path: the dataclass' field, e.g. ("dv0_kick", 0)),
        conflicting kick options, or a halo that has no solution.
    """
    name: str = "gto-l1halo"
    spacecraft: Spacecraft = Spacecraft(1000.0, 0.5, 3000.0)
    perigee_altitude_km: float = 400.0
    apogee_radius_km: float = GEO_RADIUS_KM
    omega: float | None = None          # rad; None: searched (step 1)
    tau_max: float = TAU_MAX_TABLE7     # TU, spiral length of the omega search
    energy: str = "kepler"
    omega_seed: int = 1
    arrival: HaloSpec = HaloSpec("L1", 8000.0)
    tof_days: tuple = (10.0, 35.0)
    tau_s_bounds: tuple | None = None
    tau_h_bounds: tuple | None = None
    segments: int = 4                   # multiple-shooting segments of the leg
    constants: SystemConstants = EARTH_MOON
    dv0_bounds_km_s: tuple = (0.0, 0.0)   # initial kick [km/s]; (0, 0) = none
    dv0_kick: tuple | None = None       # (dv0_km_s, alpha0, delta0) given; None: searched
    dv0_in_chi: bool = False            # the kick in chi, optimised by the NLP (kick on only)
    omega_in_chi: bool = False          # omega in chi (last), no step (1)
    omega_bounds: tuple = OMEGA_BOUNDS  # rad, with omega_in_chi
    chi_names: tuple = field(default=("tof", "tau_s", "tau_h"), init=False)
    derived: tuple = field(default=(), init=False, compare=False, repr=False)

    def __post_init__(self):
        check_spacecraft(self.spacecraft)
        h = checked("perigee_altitude_km", Positive, self.perigee_altitude_km)
        ra = checked("apogee_radius_km", Positive, self.apogee_radius_km)
        where = ("apogee_radius_km",)
        if ra <= R_EARTH_KM:
            raise field_error(where, f"{ra} km is inside the Earth (radius {R_EARTH_KM} km)")
        if ra < R_EARTH_KM + h:
            raise field_error(where, f"{ra} km is below the perigee radius {R_EARTH_KM + h} km")
        if ra >= self.constants.length_km:
            raise field_error(where, f"{ra} km must be below the Earth-Moon distance "
                                     f"{self.constants.length_km} km")
        if self.omega is not None:
            checked("omega", GtoOmega, self.omega)
        tm = checked("tau_max", Positive, self.tau_max)
        if self.T / self.c * tm >= 1.0:
            raise field_error(("tau_max",), f"{tm} TU: the spiral would burn the whole mass")
        checked("energy", Energy, self.energy)
        checked("segments", Segments, self.segments)
        object.__setattr__(self, "tof_days", checked("tof_days", TofDays, self.tof_days))
        phase_bounds(self, "tau_s_bounds", tm)
        sb = self.tau_s_bounds
        if sb[0] < 0 or sb[1] > tm:
            raise field_error(("tau_s_bounds",), f"must lie in [0, tau_max = {tm}] TU, got "
                                                 f"{list(sb)}")
        object.__setattr__(self, "dv0_bounds_km_s",
                           checked("dv0_bounds_km_s", KickBounds, self.dv0_bounds_km_s))
        if self.dv0_kick is not None:
            object.__setattr__(self, "dv0_kick", self._check_kick(self.dv0_kick))
        object.__setattr__(self, "dv0_in_chi", _flag("dv0_in_chi", self.dv0_in_chi))
        if self.dv0_in_chi:
            if not self.kick:
                raise field_error(("dv0_in_chi",), "needs the kick switched on "
                                                   "(dv0_bounds_km_s upper > 0)")
            if self.dv0_kick is not None:
                raise field_error(("dv0_kick",), "a given kick conflicts with dv0_in_chi (the "
                                                 "kick is in chi)")
            object.__setattr__(self, "chi_names", ("tof", "tau_s", "tau_h", "dv0_km_s",
                                                   "alpha0", "delta0"))
        phase_bounds(self, "tau_h_bounds", halo_of("arrival", self.arrival, self.constants).T_h)
        self._check_omega_in_chi()

    def _check_omega_in_chi(self):
        on = _flag("omega_in_chi", self.omega_in_chi)
        object.__setattr__(self, "omega_in_chi", on)
        object.__setattr__(self, "omega_bounds", checked("omega_bounds", Box, self.omega_bounds))
        if not on:
            return
        if self.omega is not None:
            raise field_error(("omega",), "a given omega conflicts with omega_in_chi (omega is "
                                          "in chi)")
        if self.kick and not self.dv0_in_chi and self.dv0_kick is None:
            raise field_error(("omega_in_chi",), "with the kick on, needs dv0_in_chi or a "
                                                 "given dv0_kick (step 1 would fix omega)")
        object.__setattr__(self, "chi_names", self.chi_names + ("omega",))

    def _check_kick(self, k):
        if not self.kick:
            raise field_error(("dv0_kick",), "needs the kick switched on (dv0_bounds_km_s "
                                             "upper > 0)")
        dv, al, de = checked("dv0_kick", GivenKick, k)
        lo, hi = self.dv0_bounds_km_s
        if not lo <= dv <= hi:
            raise field_error(("dv0_kick", 0), f"{dv} km/s outside dv0_bounds_km_s "
                                               f"[{lo}, {hi}]")
        return (dv, al, de)

    # -- units and the spiral ------------------------------------------------------------------
    @property
    def T(self):
        """T_max [m0 L/TU^2]."""
        return self.constants.thrust(self.spacecraft)

    @property
    def c(self):
        """Isp g0 [L/TU]."""
        return self.constants.exhaust_velocity(self.spacecraft)

    @property
    def rp_lu(self):
        """GTO perigee radius R_E + perigee_altitude_km [L]."""
        return (R_EARTH_KM + self.perigee_altitude_km) / self.constants.length_km

    @property
    def ra_lu(self):
        """GTO apogee radius [L]."""
        return self.apogee_radius_km / self.constants.length_km

    def omega_search(self):
        """(omega, energy, evaluations, wall_s) of step (1) (cached per process).

        Returns
        -------
        omega : float
            The best GTO orientation [rad] (no kick).
        energy : float
            The spiral's end energy there (the `energy` objective) [L^2/TU^2].
        evaluations : int
            Spirals propagated.
        wall_s : float
            Wall time [s].
        """
        return _omega(self.rp_lu, self.ra_lu, float(self.tau_max), self.constants.mu, self.T,
                      self.c, self.energy, int(self.omega_seed))

    # -- the optional initial kick -------------------------------------------------------------
    def departure_search(self):
        """Step (1) with the kick on and dv0_kick not given: omega_search.search_departure's
        result (cached per process; omega fixed if given). None otherwise.

        Returns
        -------
        object or None
            The search result (omega [rad], dv0_vu [L/TU], alpha0, delta0 [rad], energy,
            evaluations, the no-kick omega and energy).
        """
        if not self.kick or self.dv0_kick is not None or self.dv0_in_chi:
            return None
        b = tuple(float(v) * self.km_s_to_vu for v in self.dv0_bounds_km_s)
        return _departure(self.rp_lu, self.ra_lu, float(self.tau_max), self.constants.mu,
                          self.T, self.c, self.energy, int(self.omega_seed), b,
                          None if self.omega is None else float(self.omega))

    def _given_kick_vu(self):
        dv, al, de = self.dv0_kick
        return (dv * self.km_s_to_vu, al, de)

    def _omega_given_kick(self):
        return _omega_with_kick(self.rp_lu, self.ra_lu, float(self.tau_max), self.constants.mu,
                                self.T, self.c, self.energy, int(self.omega_seed),
                                self._given_kick_vu())

    @property
    def chi_kick(self) -> bool:
        """The kick is in chi (dv0_in_chi with the kick on)."""
        return self.kick and self.dv0_in_chi

    def kick_of(self, chi) -> tuple:
        """(dv0_km_s, alpha0, delta0) of the departure at chi (chi[3:6] in the kick-in-chi
        mode, kick_value otherwise).

        Parameters
        ----------
        chi : array (3,) to (7,)
            The point (class docstring); only chi[3:6] is read (the kick-in-chi mode).

        Returns
        -------
        tuple (float, float, float)
            (dv0 [km/s], alpha0 [rad], delta0 [rad]).
        """
        if self.chi_kick:
            return tuple(float(v) for v in chi[3:6])
        return self.kick_value

    @property
    def kick_value(self) -> tuple:
        """(dv0_km_s, alpha0, delta0) of the departure: given, searched, or (0, 0, 0) off
        (and in the kick-in-chi mode, where the kick is chi's: kick_of(chi)).
        """
        if not self.kick or self.chi_kick:
            return (0.0, 0.0, 0.0)
        if self.dv0_kick is not None:
            return tuple(self.dv0_kick)
        r = self.departure_search()
        return (r.dv0_vu / self.km_s_to_vu, r.alpha0, r.delta0)

    @property
    def omega_value(self) -> float:
        """The GTO orientation used [rad]: given, or step (1)'s (with the kick, if any); with
        omega in chi there is none (omega_of(chi)).

        Raises
        ------
        ValueError
            With omega_in_chi.
        """
        if self.omega_in_chi:
            raise ValueError("omega is in chi (omega_in_chi): use omega_of(chi)")
        if self.omega is not None:
            return float(self.omega)
        if self.kick and not self.dv0_in_chi:
            if self.dv0_kick is not None:
                return float(self._omega_given_kick()[0])
            return float(self.departure_search().omega)
        return self.omega_search()[0]

    def omega_of(self, chi) -> float:
        """The GTO orientation [rad] at chi: chi's last component with omega_in_chi, else
        omega_value.

        Parameters
        ----------
        chi : array
            The point (class docstring).

        Returns
        -------
        float
            omega [rad].
        """
        return float(chi[-1]) if self.omega_in_chi else self.omega_value

    @property
    def chi_departure(self) -> bool:
        """The spiral's start depends on chi (the kick or omega in chi)."""
        return self.chi_kick or self.omega_in_chi

    @property
    def gto_state(self) -> np.ndarray:
        """The GTO perigee state (6, before any kick); with omega in chi: gto_state_of(chi)."""
        return spiral.gto_perigee_state(self.rp_lu, self.ra_lu, self.omega_value,
                                        self.constants.mu)

    def gto_state_of(self, chi) -> np.ndarray:
        """The GTO perigee state (6, before any kick) at chi's omega."""
        return spiral.gto_perigee_state(self.rp_lu, self.ra_lu, self.omega_of(chi),
                                        self.constants.mu)

    def start_state_of(self, chi) -> np.ndarray:
        """The spiral's start (6) at chi (start_state unless the kick is in chi).

        Parameters
        ----------
        chi : array (3,) to (7,)
            The point (class docstring); its kick, if in chi, is added at the perigee.

        Returns
        -------
        array (6,)
            The perigee state plus the kick, synodic, nondimensional.
        """
        if not self.chi_departure:
            return self.start_state
        dv, al, de = self.kick_of(chi)
        return spiral.gto_start_state(self.rp_lu, self.ra_lu, self.omega_of(chi),
                                      self.constants.mu, dv * self.km_s_to_vu, al, de)

    @property
    def start_state(self) -> np.ndarray:
        """The spiral's start (6): the GTO perigee state plus the kick (= gto_state off; in
        the kick-in-chi mode the unkicked one: start_state_of(chi)).
        """
        if not self.kick or self.chi_kick:
            return self.gto_state
        dv, al, de = self.kick_value
        return spiral.gto_start_state(self.rp_lu, self.ra_lu, self.omega_value,
                                      self.constants.mu, dv * self.km_s_to_vu, al, de)

    @property
    def spiral(self) -> spiral.Spiral:
        """The tangential-thrust spiral (eq. 42) from start_state over [0, tau_s upper bound] TU,
        with dense output (cached per process).
        """
        return _spiral(tuple(map(float, self.start_state)), float(self.tau_s_bounds[1]),
                       self.constants.mu, self.T, self.c)

    @property
    def act_origin(self):
        """The ACT frame's origin: the Earth, (-mu, 0, 0)."""
        return (-self.constants.mu, 0.0, 0.0)

    def leg_solver(self):
        """The leg's shooter: multiple shooting with `segments` segments.

        Returns
        -------
        MultipleShootingLegSolver
            For this spacecraft and system.
        """
        return MultipleShootingLegSolver(self.spacecraft, self.constants, self.segments)

    # -- the parametric problem (CurveToHaloChi: the spiral is the departure curve) ----------
    _chi_bounds = ("tau_s_bounds", "tau_h_bounds")

    def _departure_curve(self):
        return self.spiral

    def _departure_rate(self, t):
        return self.spiral.rate(t)      # 7 rows: the departure mass falls along the spiral

    # -- the kick in chi: chi = (TOF, tau_s, tau_h, dv0_km_s, alpha0, delta0) ----------------
    def lower(self):
        """Lower bounds of chi, in chi_names order.

        Returns
        -------
        array (3,) to (7,)
            [TOF [TU], tau_s [TU], tau_h [TU]]; with the kick in chi + [dv0 lower [km/s],
            -pi, -pi/2]; with omega in chi + [omega_bounds lower [rad]].
        """
        b = super().lower()
        if self.chi_kick:
            b = np.r_[b, self.dv0_bounds_km_s[0], -math.pi, -math.pi / 2]
        if self.omega_in_chi:
            b = np.r_[b, self.omega_bounds[0]]
        return b

    def upper(self):
        """Upper bounds of chi, as `lower`; the kick's (in chi): dv0 upper [km/s], pi, pi/2;
        omega's (in chi): omega_bounds upper [rad]."""
        b = super().upper()
        if self.chi_kick:
            b = np.r_[b, self.dv0_bounds_km_s[1], math.pi, math.pi / 2]
        if self.omega_in_chi:
            b = np.r_[b, self.omega_bounds[1]]
        return b

    def _phase_periods(self):
        # (TOF, tau_s, tau_h [, kick] [, omega]): the spiral is not periodic; omega is when
        # its bounds span 2 pi
        per = [math.nan, math.nan, self.halo2.T_h] + [math.nan] * (len(self.chi_names) - 3)
        if self.omega_in_chi:
            per[-1] = 2 * math.pi
        return per

    def _kick_vu(self, kick):
        dv, al, de = kick
        return (float(dv) * self.km_s_to_vu, float(al), float(de))

    def _x0_kicked(self, kick_vu, tau_s, omega):
        return kicked_x0(self.rp_lu, self.ra_lu, float(omega), self.constants.mu,
                          self.T, self.c, tuple(map(float, kick_vu)), float(tau_s)).copy()

    def _x0_at(self, chi, kick_vu=None, omega=None):
        """x0 at chi (the chi-departure modes), kick [L/TU, rad, rad] and omega as given."""
        k = self._kick_vu(self.kick_of(chi)) if kick_vu is None else kick_vu
        om = self.omega_of(chi) if omega is None else omega
        return self._x0_kicked(k, float(chi[1]), om)

    def boundary(self, chi):
        """The fixed boundary states of the TPBVP at chi.

        Parameters
        ----------
        chi : array (3,) to (7,)
            The point (class docstring).

        Returns
        -------
        x0 : array (7,)
            The spiral's state at tau_s: [r, v] (synodic, nondimensional) and m in m0 units.
        xf : array (6,)
            The halo point at tau_h.
        tof : float
            Time of flight [TU].
        """
        if not self.chi_departure:
            return super().boundary(chi)
        return self._x0_at(chi), self.halo2.state(float(chi[2])), float(chi[0])

    def boundary_jacobian(self, chi):
        """(dx0/dchi (7, n), dxf/dchi (6, n), dtof/dchi (n,)); with the kick in chi, the kick
        columns (per km/s, rad, rad) by central differences of the spiral propagation
        (KICK_FD_STEPS), their mass row 0; with omega in chi, its column (per rad) the same way
        (OMEGA_FD_STEP), mass row 0.

        Parameters
        ----------
        chi : array (3,) to (7,)
            The point (class docstring); n = len(chi).

        Returns
        -------
        d0 : array (7, n)
            dx0/dchi (the spiral's rate in the tau_s column).
        df : array (6, n)
            dxf/dchi (the halo's rate in the tau_h column).
        dt : array (n,)
            dTOF/dchi.
        """
        if not self.chi_departure:
            return super().boundary_jacobian(chi)
        n = len(chi)
        k = np.array(self._kick_vu(self.kick_of(chi)))
        om = self.omega_of(chi)
        d0, df, dt = np.zeros((7, n)), np.zeros((6, n)), np.zeros(n)
        d0[:, 1] = spiral.rhs(self._x0_at(chi, k, om), self.constants.mu, self.T, self.c)
        if self.chi_kick:
            for j, h in enumerate(KICK_FD_STEPS):
                kp, km = k.copy(), k.copy()
                kp[j] += h
                km[j] -= h
                d0[:6, 3 + j] = (self._x0_at(chi, kp, om)[:6] -
                                 self._x0_at(chi, km, om)[:6]) / (2 * h)
            d0[:, 3] *= self.km_s_to_vu
        if self.omega_in_chi:
            h = OMEGA_FD_STEP
            d0[:6, n - 1] = (self._x0_at(chi, k, om + h)[:6] -
                             self._x0_at(chi, k, om - h)[:6]) / (2 * h)
        df[:, 2] = self.halo2.state_rate(float(chi[2]))
        dt[0] = 1.0
        return d0, df, dt

    def departure_record(self, chi):
        """The record's "departure" entry at chi (cr3bp.store format).

        Parameters
        ----------
        chi : array (3,) to (7,)
            The point (class docstring); its kick, if in chi, goes in the entry.

        Returns
        -------
        dict
            type "gto", the GTO (perigee altitude, apogee radius [km], R_E), omega [rad] and how
            it was found, the spiral's start state; with the kick also dv0_km_s, its direction and
            the unkicked gto_perigee_state.
        """
        om = self.omega_of(chi)
        objective = "in chi (global stage and NLP)" if self.omega_in_chi else \
            f"{self.energy} energy after tau_max = {self.tau_max} TU"
        d = dict(type="gto", perigee_altitude_km=float(self.perigee_altitude_km),
                 apogee_radius_km=float(self.apogee_radius_km), r_earth_km=R_EARTH_KM,
                 omega=float(om), omega_given=self.omega is not None,
                 omega_objective=objective,
                 frame="geocentric, Earth-Moon plane, prograde; synodic axes at t0",
                 state=list(map(float, self.start_state_of(chi))))
        if self.omega_in_chi:
            d.update(omega_in_chi=True)
        if not self.kick:
            if self.omega is None and not self.omega_in_chi:
                _, e, n, _ = self.omega_search()
                d.update(omega_energy=float(e), omega_evaluations=int(n))
            return d
        dv, al, de = self.kick_of(chi)
        d.update(dv0_km_s=float(dv), dv0_direction=dict(
            alpha0=float(al), delta0=float(de),
            unit=list(map(float, spiral.gto_kick_direction(om, al, de))),
            frame="at the GTO perigee: u = cos(delta0) (cos(alpha0) u_t + sin(alpha0) u_r) + "
                  "sin(delta0) u_h; u_t perigee velocity (inertial), u_r radial, "
                  "u_h = u_r x u_t (inertial axes)"),
            gto_perigee_state=list(map(float, self.gto_state_of(chi))),
            kick_given=self.dv0_kick is not None, kick_point="GTO perigee (true anomaly 0)",
            propellant="none (impulse given by the launcher / a hybrid system)")
        if self.chi_kick or self.omega_in_chi:
            d.update(kick_in_chi=self.chi_kick)
            if self.omega is None and not self.omega_in_chi:
                _, e, n, _ = self.omega_search()
                d.update(self._search_fields(", no kick (the kick is in chi)", e, n))
            return d
        r = self.departure_search()
        if r is not None:
            over = " over (omega, dv0, alpha0, delta0)" if self.omega is None else \
                " over (dv0, alpha0, delta0) at the given omega"
            d.update(self._search_fields(over, r.energy, r.evaluations),
                     omega_no_kick=float(r.omega_no_kick),
                     omega_energy_no_kick=float(r.energy_no_kick))
        elif self.omega is None:
            _, e, n, _ = self._omega_given_kick()
            d.update(self._search_fields(" over omega, with the given kick", e, n))
        return d

    def _search_fields(self, over: str, energy, evaluations) -> dict:
        """Step (1)'s record fields: its objective (`over`: what it searched), the energy
        it reached and the spirals it propagated."""
        return dict(omega_objective=f"{self.energy} energy after tau_max = {self.tau_max} TU"
                                    f"{over}",
                    omega_energy=float(energy), omega_evaluations=int(evaluations))

    def spiral_record(self, chi):
        """The record's "spiral" entry at chi: the tangential spiral flown before the leg.

        Parameters
        ----------
        chi : array (3,) to (7,)
            The point (class docstring); chi[1] = tau_s is the spiral's duration.

        Returns
        -------
        dict
            law, duration tau_s [TU], state0, m0_kg, m_end_kg and state_end (synodic).
        """
        ts = float(chi[1])
        m0 = self.spacecraft.m0_kg
        if self.chi_departure:
            x0 = self.boundary(chi)[0]
            return dict(law="tangential maximum thrust along the synodic velocity (eq. 42)",
                        duration=ts, state0=list(map(float, self.start_state_of(chi))),
                        m0_kg=float(m0), m_end_kg=float(x0[6] * m0),
                        state_end=list(map(float, x0[:6])))
        return dict(law="tangential maximum thrust along the synodic velocity (eq. 42)",
                    duration=ts, state0=list(map(float, self.start_state)), m0_kg=float(m0),
                    m_end_kg=float(self.spiral.mass(ts) * m0),
                    state_end=list(map(float, self.spiral.state(ts)[:6])))

    def arrival_record(self, chi):
        """The record's "arrival" entry at chi: halo_arrival_record's dict at tau_h = chi[2]
        (class docstring)."""
        return halo_arrival_record(self.arrival, self.halo2, float(chi[2]))

    def spec(self):
        """The record's "problem" entry: the GTO, omega, tau_max, bounds and segments.

        Returns
        -------
        dict
            name, perigee_altitude_km, apogee_radius_km, omega [rad or None], tau_max [TU],
            energy, tof_days [d], tau_s_bounds and tau_h_bounds [TU], segments and, with the
            kick on, its fields.
        """
        return dict(name=self.name, perigee_altitude_km=self.perigee_altitude_km,
                    apogee_radius_km=self.apogee_radius_km, omega=self.omega,
                    tau_max=self.tau_max, energy=self.energy, tof_days=list(self.tof_days),
                    tau_s_bounds=list(self.tau_s_bounds), tau_h_bounds=list(self.tau_h_bounds),
                    segments=self.segments, **self.kick_fields(), **self.omega_fields())

    def omega_fields(self):
        """{"omega_in_chi": True, "omega_bounds": [lo, hi]} with omega in chi, {} without
        (records and definitions unchanged)."""
        if not self.omega_in_chi:
            return {}
        return dict(omega_in_chi=True, omega_bounds=list(self.omega_bounds))

    def kick_fields(self):
        """{"dv0_bounds_km_s": [lo, hi][, "dv0_kick": [...]]} with the kick on, {} without
        (records and definitions unchanged)."""
        if not self.kick:
            return {}
        d = dict(dv0_bounds_km_s=list(self.dv0_bounds_km_s))
        if self.dv0_kick is not None:
            d["dv0_kick"] = list(self.dv0_kick)
        if self.dv0_in_chi:
            d["dv0_in_chi"] = True
        return d
