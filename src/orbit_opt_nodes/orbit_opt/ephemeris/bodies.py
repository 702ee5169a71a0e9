"""Bodies by name: DE421's planets, the catalogued small bodies and the bodies a problem
declares itself, through one registry and one body_state(name, t).

A body definition (BodyDefinition, the `bodies.<name>` section of an interplanetary
definition) is one of two forms:

  elements   osculating heliocentric Keplerian elements, propagated two-body with the GM they
             were fitted with, at most MAX_PROPAGATION_DAYS from their epoch; the catalogued
             small bodies (small_bodies.json) are such definitions, read by the same code;
  spk        a JPL SPK kernel (e.g. a Horizons small-body kernel, SPK type 21), read with
             CSPICE (spiceypy), inside the kernel's own coverage of the body.

Registering a definition under a name (register) makes body_state(name, t) know it in the
whole process; interplanetary.problem registers a definition's bodies when the definition is
built, so every process that loads the problem (evaluators get it as JSON) knows them. Names
are case-insensitive; a user body must not shadow a DE421 body, and a name registered again
must come with the same definition. A catalogued small body's name may be declared only with
the catalogue's own definition.

Conventions as in de421.py: heliocentric ICRF (equatorial) states, epochs MJD2000 TDB
(JD - 2451544.5), km, km/s, km/s^2 (day = 86400 s). The acceleration of a catalogued or
elements body is the two-body one with the elements' GM, that of an SPK body the two-body
one with DE421's GM of the Sun (MU_SUN_KM3_S2).
"""
from __future__ import annotations

import dataclasses
import math
import os
import threading
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, Strict, field_validator
from pydantic.dataclasses import dataclass

from orbit_opt import schema
from orbit_opt.constants import AU_KM, DAY_S, MJD2000_JD
from orbit_opt.ephemeris import de421
from orbit_opt.ephemeris.de421 import MU_SUN_KM3_S2, EpochOutOfRange
from orbit_opt.schema import SECTION, FieldError, Finite, Int, NonNegative, Positive, checked

# Two-body propagation of osculating elements is meaningless a century away from their epoch
MAX_PROPAGATION_DAYS = 100 * 365.25
# The J2000 ecliptic of the elements' frame "ecliptic_j2000": the IAU 1976 obliquity
# 84381.448 arcsec, the value JPL Horizons uses for its "IAU76/J2000" ecliptic.
OBLIQUITY_ARCSEC = 84381.448
FRAMES = ("ecliptic_j2000", "icrf")
# SPK centres a state can be referred to the Sun from: the Sun itself, or through DE421
SPK_CENTERS = {10: "sun", 0: "ssb", 1: "mercury", 2: "venus", 3: "emb", 4: "mars",
               5: "jupiter", 6: "saturn", 7: "uranus", 8: "neptune", 9: "pluto", 399: "earth"}

# A body's name: words, digits, spaces and - _ . ( ) + (the catalogue's "1991 VG" has a space)
_BODY_NAME = r"^[A-Za-z0-9](?:[A-Za-z0-9 _.()+-]*[A-Za-z0-9_.()+-])?$"
BodyName = Annotated[str, Strict(), Field(min_length=1, max_length=100, pattern=_BODY_NAME)]


def _one_of(obj, names: tuple, what: str):
    """FieldError unless exactly one of the fields `names` of obj is set."""
    given = [n for n in names if getattr(obj, n) is not None]
    if not given:
        raise FieldError(f"give one of {' or '.join(names)} ({what})", ())
    if len(given) > 1:
        raise FieldError(f"{given[1]}: give {' or '.join(names)}, not both", (given[1],))


# ---- the two forms of a body ---------------------------------------------------------------
@checked("elements")
@dataclass(config=SECTION, frozen=True, kw_only=True)
class Elements:
    """Osculating heliocentric Keplerian elements of a closed orbit, propagated two-body with
    the GM they were fitted with (gm_km3_s2, or mu_au3_d2 in the source's AU au_km), at most
    100 years from their epoch. Give exactly one of a_au / a_km, of epoch_jd_tdb /
    epoch_mjd2000 and of gm_km3_s2 / mu_au3_d2."""
    a_au: Positive | None = None
    """Semi-major axis [AU, of au_km]."""
    a_km: Positive | None = None
    """Semi-major axis [km]."""
    e: Annotated[NonNegative, Field(lt=1)]
    """Eccentricity: 0 <= e < 1."""
    i_deg: Annotated[Finite, Field(ge=0, le=180)]
    """Inclination to the frame's reference plane [deg], 0..180."""
    raan_deg: Finite
    """Longitude of the ascending node [deg]."""
    argp_deg: Finite
    """Argument of periapsis [deg]."""
    mean_anomaly_deg: Finite
    """Mean anomaly at the epoch [deg]."""
    epoch_jd_tdb: Finite | None = None
    """Epoch of the elements [JD, TDB]."""
    epoch_mjd2000: Finite | None = None
    """Epoch of the elements [MJD2000 = JD - 2451544.5, TDB]."""
    frame: Literal[FRAMES]
    """Reference frame: "ecliptic_j2000" (the J2000 ecliptic and equinox with the IAU 1976
    obliquity 84381.448 arcsec, JPL Horizons' "IAU76/J2000" ecliptic) or "icrf" (equatorial,
    the axes of DE421)."""
    gm_km3_s2: Positive | None = None
    """GM the elements were fitted with [km^3/s^2] (e.g. JPL's Sun 1.32712440041e11)."""
    mu_au3_d2: Positive | None = None
    """GM the elements were fitted with [AU^3/day^2, of au_km], as small-body sources give it."""
    au_km: Positive | None = None
    """The AU of a_au and mu_au3_d2 [km]; default 149597870.7 (IAU 2012). Only with a_au or
    mu_au3_d2."""

    def __post_init__(self):
        _one_of(self, ("a_au", "a_km"), "the semi-major axis")
        _one_of(self, ("epoch_jd_tdb", "epoch_mjd2000"), "the elements' epoch")
        _one_of(self, ("gm_km3_s2", "mu_au3_d2"), "the GM the elements were fitted with")
        if self.au_km is not None and self.a_au is None and self.mu_au3_d2 is None:
            raise FieldError("au_km: only with a_au or mu_au3_d2", ("au_km",))

    @property
    def au(self) -> float:
        """The AU of a_au and mu_au3_d2 [km]."""
        return AU_KM if self.au_km is None else self.au_km

    @property
    def epoch_as_mjd2000(self) -> float:
        """The epoch [MJD2000, TDB]."""
        return self.epoch_mjd2000 if self.epoch_mjd2000 is not None else \
            self.epoch_jd_tdb - MJD2000_JD

    @property
    def mu_km3_s2(self) -> float:
        """The elements' GM [km^3/s^2]."""
        if self.gm_km3_s2 is not None:
            return self.gm_km3_s2
        return self.mu_au3_d2 * self.au ** 3 / DAY_S ** 2

    def days_from_epoch(self, t_mjd2000: float) -> float:
        """t - epoch [days]."""
        if self.epoch_jd_tdb is not None:
            return t_mjd2000 + MJD2000_JD - self.epoch_jd_tdb
        return t_mjd2000 - self.epoch_mjd2000


@checked("spk")
@dataclass(config=SECTION, frozen=True, kw_only=True)
class Spk:
    """A body's states from a JPL SPK kernel (any SPK type; Horizons' small-body kernels are
    type 21), read with CSPICE within the kernel's coverage of naif_id."""
    path: Annotated[str, Strict(), Field(min_length=1)]
    """The kernel file; a relative path is taken from the problem file's directory (from the
    current directory for a problem not read from a file) and kept absolute."""
    naif_id: Int
    """The body's NAIF id in the kernel (e.g. 2099942 for Apophis)."""
    center_naif_id: Int = 10
    """The NAIF id the kernel gives the body's states relative to: 10 (the Sun, default), or
    0 (the solar-system barycentre), 1-9 (planetary barycentres), 399 (the Earth), which are
    referred to the Sun through DE421."""

    @field_validator("path")
    @classmethod
    def _absolute(cls, v: str) -> str:
        return os.path.normpath(os.path.abspath(os.path.expanduser(v)))

    def __post_init__(self):
        if self.center_naif_id not in SPK_CENTERS:
            raise FieldError(f"center_naif_id: {self.center_naif_id} is not supported; one of "
                             f"{sorted(SPK_CENTERS)}", ("center_naif_id",))
        kernel = _kernel(self.path)
        segs = [s for s in kernel.segments if s[0] == self.naif_id]
        if not segs:
            raise FieldError(f"naif_id: {self.naif_id} is not in the kernel {self.path!r} "
                             f"(it holds {sorted({s[0] for s in kernel.segments})})",
                             ("naif_id",))
        centers = sorted({s[1] for s in segs})
        if centers != [self.center_naif_id]:
            raise FieldError(f"center_naif_id: the kernel gives {self.naif_id} relative to "
                             f"{centers}, not {self.center_naif_id}", ("center_naif_id",))


@checked()
@dataclass(config=SECTION, frozen=True, kw_only=True)
class BodyDefinition:
    """A body of the problem's own, used in nodes by its name like a DE421 body: exactly one
    of `elements` and `spk`."""
    elements: Elements | None = None
    """Osculating heliocentric Keplerian elements."""
    spk: Spk | None = None
    """A JPL SPK kernel holding the body."""

    def __post_init__(self):
        _one_of(self, ("elements", "spk"), "how the body's states are given")

    def to_dict(self) -> dict:
        """The definition as plain data (parse's input): the form given, its fields that are
        set."""
        if self.elements is not None:
            return {"elements": {k: v for k, v in dataclasses.asdict(self.elements).items()
                                 if v is not None}}
        return {"spk": dataclasses.asdict(self.spk)}


def parse(definition, where: tuple = ()) -> BodyDefinition:
    """A validated BodyDefinition from plain data (or one already built).

    Parameters
    ----------
    definition : dict or BodyDefinition
        {"elements": {...}} or {"spk": {...}}.
    where : tuple, optional
        The definition's path in the problem (e.g. ("bodies", "comet-x")).

    Returns
    -------
    BodyDefinition

    Raises
    ------
    FieldError
        For the first invalid field, e.g. "bodies.comet-x.spk.naif_id: ...".
    """
    if isinstance(definition, BodyDefinition):
        return definition
    return schema.validate(BodyDefinition, definition, where)


# ---- states ----------------------------------------------------------------------------------
def ecliptic_to_icrf(obliquity_arcsec: float) -> np.ndarray:
    """The rotation of J2000 ecliptic vectors into the ICRF (equatorial) for an obliquity."""
    eps = math.radians(obliquity_arcsec / 3600.0)
    c, s = math.cos(eps), math.sin(eps)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


_ROTATION = {"ecliptic_j2000": ecliptic_to_icrf(OBLIQUITY_ARCSEC), "icrf": np.eye(3)}


def _kepler(a, e, i_deg, raan_deg, argp_deg, m0_deg, mu, dt):
    """r, v in the elements' frame and units (a in L, mu in L^3/T^2, dt in T), two-body."""
    i, O, w = (math.radians(x) for x in (i_deg, raan_deg, argp_deg))
    n = math.sqrt(mu / a ** 3)
    M = math.radians(m0_deg) + n * dt
    M = math.remainder(M, 2.0 * math.pi)
    E = M if e < 0.8 else math.pi
    for _ in range(50):
        dE = (E - e * math.sin(E) - M) / (1.0 - e * math.cos(E))
        E -= dE
        if abs(dE) < 1e-15:
            break
    cE, sE = math.cos(E), math.sin(E)
    b = a * math.sqrt(1.0 - e * e)
    r_pf = np.array([a * (cE - e), b * sE, 0.0])
    edot = n / (1.0 - e * cE)
    v_pf = np.array([-a * sE * edot, b * cE * edot, 0.0])
    cO, sO, cw, sw = math.cos(O), math.sin(O), math.cos(w), math.sin(w)
    ci, si = math.cos(i), math.sin(i)
    R = np.array([[cO * cw - sO * sw * ci, -cO * sw - sO * cw * ci, sO * si],
                  [sO * cw + cO * sw * ci, -sO * sw + cO * cw * ci, -cO * si],
                  [sw * si, cw * si, ci]])
    return R @ r_pf, R @ v_pf


def elements_state(el: Elements, t_mjd2000: float, name: str = "body"):
    """Heliocentric ICRF r [km], v [km/s], a [km/s^2] from elements (two-body with their GM).

    Kepler's equation is solved in the elements' own units (AU and days for a_au with
    mu_au3_d2, km and s otherwise), then the state is rotated into the ICRF and scaled to km.

    Raises
    ------
    EpochOutOfRange
        More than MAX_PROPAGATION_DAYS from the elements' epoch (or a NaN epoch).
    """
    dt = el.days_from_epoch(t_mjd2000)
    if not abs(dt) <= MAX_PROPAGATION_DAYS:          # also catches NaN
        epoch = f"JD {el.epoch_jd_tdb}" if el.epoch_jd_tdb is not None else \
            f"MJD2000 {el.epoch_mjd2000}"
        raise EpochOutOfRange(
            f"epoch {t_mjd2000} MJD2000 is {dt:.0f} days from {name!r}'s element epoch "
            f"({epoch}); small bodies are propagated at most {MAX_PROPAGATION_DAYS:.0f} days")
    if el.a_au is not None and el.mu_au3_d2 is not None:     # AU, AU/day (the sources' units)
        a, mu, length, time = el.a_au, el.mu_au3_d2, el.au, DAY_S
    else:                                                    # km, km/s
        a = el.a_km if el.a_km is not None else el.a_au * el.au
        mu, length, time, dt = el.mu_km3_s2, 1.0, 1.0, dt * DAY_S
    r, v = _kepler(a, el.e, el.i_deg, el.raan_deg, el.argp_deg, el.mean_anomaly_deg, mu, dt)
    Q = _ROTATION[el.frame]
    r, v = Q @ r * length, Q @ v * length / time
    return r, v, -el.mu_km3_s2 * r / np.linalg.norm(r) ** 3


# ---- SPK kernels (CSPICE) ------------------------------------------------------------------
# CSPICE keeps global state (loaded kernels, the DAF search, its error status) and is not
# thread-safe: every spiceypy call below holds this lock.
_SPICE_LOCK = threading.RLock()
_KERNELS: dict = {}          # absolute path -> _Kernel (as read at the file's (mtime, size))
_LOADED: set = set()         # paths furnsh'ed (each kernel is loaded once)


@dataclasses.dataclass(frozen=True)
class _Kernel:
    stamp: tuple             # (mtime_ns, size) of the file read
    segments: tuple          # (target, center, frame code, SPK type, et0, et1) per segment
    coverage: dict           # target -> ((et0, et1), ...) of spkcov [s past J2000 TDB]


def _spice_error(exc) -> str:
    return (getattr(exc, "long", "") or getattr(exc, "short", "") or str(exc)).strip()


def _kernel(path: str) -> _Kernel:
    """The segments and coverage of an SPK kernel, read once per file version.

    Raises
    ------
    FieldError
        At ("path",): no such file, not an SPK kernel, or unreadable.
    """
    import spiceypy
    from spiceypy.utils.exceptions import SpiceyError
    try:
        st = os.stat(path)
    except OSError:
        raise FieldError(f"path: no such file {path!r}", ("path",)) from None
    if not os.path.isfile(path):
        raise FieldError(f"path: {path!r} is not a file", ("path",))
    stamp = (st.st_mtime_ns, st.st_size)
    with _SPICE_LOCK:
        known = _KERNELS.get(path)
        if known is not None and known.stamp == stamp:
            return known
        try:
            arch, kind = spiceypy.getfat(path)
        except SpiceyError as exc:
            raise FieldError(f"path: {path!r} is not an SPK kernel ({_spice_error(exc)})",
                             ("path",)) from None
        if (arch, kind) != ("DAF", "SPK"):
            seen = "SPICE does not recognise the file" if "?" in (arch, kind) else \
                f"SPICE reads it as a {arch} {kind} file"
            raise FieldError(f"path: {path!r} is not an SPK kernel ({seen})", ("path",))
        try:
            handle = spiceypy.dafopr(path)
            segments = []
            try:
                spiceypy.dafbfs(handle)
                while spiceypy.daffna():
                    dc, ic = spiceypy.dafus(spiceypy.dafgs(), 2, 6)
                    segments.append((int(ic[0]), int(ic[1]), int(ic[2]), int(ic[3]),
                                     float(dc[0]), float(dc[1])))
            finally:
                spiceypy.dafcls(handle)
            coverage = {}
            for target in sorted({s[0] for s in segments}):
                win = spiceypy.spkcov(path, target)
                coverage[target] = tuple(tuple(map(float, spiceypy.wnfetd(win, i)))
                                         for i in range(spiceypy.wncard(win)))
            for code in sorted({s[2] for s in segments}):
                if not spiceypy.frmnam(code):
                    raise FieldError(f"path: {path!r} gives states in frame code {code}, "
                                     "which SPICE knows only from a frame kernel", ("path",))
        except SpiceyError as exc:
            raise FieldError(f"path: {path!r} is not a readable SPK kernel "
                             f"({_spice_error(exc)})", ("path",)) from None
        if path in _LOADED:          # the file changed since it was loaded: load it again
            spiceypy.unload(path)
            _LOADED.discard(path)
        _KERNELS[path] = known = _Kernel(stamp, tuple(segments), coverage)
        return known


def _mjd(et: float) -> float:
    return et / DAY_S + 0.5


def _spk_intervals(spk: Spk) -> list:
    """[(lo, hi)] MJD2000 of the kernel's coverage of the body (within DE421's span when the
    centre is referred to the Sun through DE421)."""
    out = [(_mjd(a), _mjd(b)) for a, b in _kernel(spk.path).coverage.get(spk.naif_id, ())]
    if spk.center_naif_id != 10:
        lo, hi = de421.ephemeris().span_mjd2000
        out = [(max(a, lo), min(b, hi)) for a, b in out if min(b, hi) >= max(a, lo)]
    return out


def spk_state(spk: Spk, t_mjd2000: float, name: str = "body"):
    """Heliocentric ICRF r [km], v [km/s], a [km/s^2] of an SPK body (two-body acceleration
    with DE421's GM of the Sun).

    Raises
    ------
    EpochOutOfRange
        Outside the kernel's coverage of the body.
    """
    import spiceypy
    from spiceypy.utils.exceptions import SpiceyError
    et = (float(t_mjd2000) - 0.5) * DAY_S             # s past J2000 (JD 2451545.0) TDB
    with _SPICE_LOCK:
        kernel = _KERNELS.get(spk.path) or _kernel(spk.path)
        cover = kernel.coverage.get(spk.naif_id, ())
        if not any(a <= et <= b for a, b in cover):  # also NaN
            raise EpochOutOfRange(
                f"epoch {t_mjd2000} MJD2000 is outside {name!r}'s SPK coverage "
                f"{[(round(_mjd(a), 3), round(_mjd(b), 3)) for a, b in cover]} MJD2000 "
                f"({spk.path})")
        if spk.path not in _LOADED:
            spiceypy.furnsh(spk.path)
            _LOADED.add(spk.path)
        try:
            # SPICE's "J2000" frame is the axes of the JPL ephemerides, i.e. the ICRF that
            # DE421 is given in: NAIF treats J2000 and ICRF as one frame (it does not model
            # the ~20 mas frame bias to the dynamical J2000/FK5 axes), so these states and
            # de421.py's share their axes. Relative to the Sun (10) unless the kernel's
            # centre is another body, referred to the Sun below through DE421.
            state, _ = spiceypy.spkgeo(spk.naif_id, et, "J2000", spk.center_naif_id)
        except SpiceyError as exc:
            raise EpochOutOfRange(f"epoch {t_mjd2000} MJD2000: {name!r} from "
                                  f"{spk.path}: {_spice_error(exc)}") from None
    r, v = np.array(state[:3], float), np.array(state[3:], float)
    if spk.center_naif_id == 0:                       # SSB -> Sun through DE421
        rs, vs, _ = de421.planet_state("sun", t_mjd2000, center="ssb")
        r, v = r - rs, v - vs
    elif spk.center_naif_id != 10:                    # a DE421 body's heliocentric state
        rc, vc, _ = de421.planet_state(SPK_CENTERS[spk.center_naif_id], t_mjd2000)
        r, v = r + rc, v + vc
    return r, v, -MU_SUN_KM3_S2 * r / np.linalg.norm(r) ** 3


def state_of(definition: BodyDefinition, t_mjd2000: float, name: str = "body"):
    """Heliocentric ICRF (r km, v km/s, a km/s^2) of a body definition at t [MJD2000, TDB]."""
    if definition.elements is not None:
        return elements_state(definition.elements, t_mjd2000, name)
    return spk_state(definition.spk, t_mjd2000, name)


def coverage_of(definition: BodyDefinition) -> list:
    """[(lo, hi)] MJD2000 where the definition gives states: MAX_PROPAGATION_DAYS either side
    of the elements' epoch, or the kernel's coverage of the body (spkcov)."""
    if definition.elements is not None:
        t = definition.elements.epoch_as_mjd2000
        return [(t - MAX_PROPAGATION_DAYS, t + MAX_PROPAGATION_DAYS)]
    return _spk_intervals(definition.spk)


# ---- the registry ------------------------------------------------------------------------------
_LOCK = threading.Lock()
_REGISTRY: dict = {}         # name.lower() -> (name as registered, BodyDefinition)


def _key(name) -> str:
    return name.lower() if isinstance(name, str) else ""


# The catalogued small bodies: small_bodies.py hands its lookup over when it is imported
# (orbit_opt.ephemeris imports it), so that this module does not import it back.
_CATALOGUE = {"known": lambda name: False, "definition": lambda name: None}


def use_catalogue(known, definition) -> None:
    """Take the catalogue's lookup: known(name) -> bool, definition(name) -> BodyDefinition
    or None (listed without elements)."""
    _CATALOGUE.update(known=known, definition=definition)


def _catalogued(name):
    """(True, definition or None) for a catalogued small body, (False, None) otherwise."""
    if isinstance(name, str) and _CATALOGUE["known"](name):
        return True, _CATALOGUE["definition"](name)
    return False, None


def _difference(old, new, path=()) -> tuple:
    """The path of the first field where two definitions differ (() if equal)."""
    for f in dataclasses.fields(new):
        a, b = getattr(old, f.name), getattr(new, f.name)
        if a == b:
            continue
        if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
            return _difference(a, b, path + (f.name,))
        return path + (f.name,)
    return ()


def _check(name, definition: BodyDefinition, where: tuple):
    """FieldError if `name` cannot take `definition` (the registry's lock held)."""
    if not isinstance(name, str) or not name:
        raise FieldError(f"{schema.path_of(where) or 'bodies'}: a body needs a name", where)
    lead = schema.path_of(where) or repr(name)
    if _key(name) in de421.BODIES:
        raise FieldError(f"{lead}: {name!r} is a DE421 body; a body of the problem's own "
                         "must not shadow it (choose another name)", where)
    known = _REGISTRY.get(_key(name))
    if known is not None and known[1] != definition:
        diff = where + _difference(known[1], definition)
        raise FieldError(f"{schema.path_of(diff)}: {name!r} is already registered with "
                         f"another definition (as {known[0]!r}); choose another name", diff)
    catalogued, cat_def = _catalogued(name)
    if known is None and catalogued and cat_def is not None and cat_def != definition:
        diff = where + _difference(cat_def, definition)
        raise FieldError(f"{schema.path_of(diff)}: {name!r} is a catalogued small body "
                         "(small_bodies.json) with another definition; choose another name",
                         diff)
    if definition.spk is not None:         # SPICE takes an id from whichever kernel it has
        spk = definition.spk
        for other, d in _REGISTRY.values():
            if d.spk is None or d.spk.path == spk.path or _key(other) == _key(name):
                continue
            ids = {s[0] for s in _kernel(d.spk.path).segments}
            if spk.naif_id in ids or d.spk.naif_id in {s[0] for s in _kernel(spk.path).segments}:
                clash = spk.naif_id if spk.naif_id in ids else d.spk.naif_id
                raise FieldError(
                    f"{schema.path_of(where + ('spk', 'naif_id'))}: NAIF id {clash} is in "
                    f"both {spk.path!r} and {d.spk.path!r} (body {other!r}); SPICE would "
                    "read it from whichever was loaded last", where + ("spk", "naif_id"))


def check_registrable(name: str, definition, where: tuple = ()) -> BodyDefinition:
    """What register(name, definition, where) would refuse, without registering.

    Returns
    -------
    BodyDefinition
        The validated definition.

    Raises
    ------
    FieldError
        As register.
    """
    d = parse(definition, where)
    with _LOCK:
        _check(name, d, tuple(where))
    return d


def register(name: str, definition, where: tuple = ()) -> BodyDefinition:
    """Make body_state(name, t) give the definition's states in this process (thread-safe).

    Parameters
    ----------
    name : str
        The body's name (case-insensitive).
    definition : dict or BodyDefinition
        {"elements": {...}} or {"spk": {...}} (BodyDefinition's fields).
    where : tuple, optional
        The definition's path in the problem, for the errors (e.g. ("bodies", "comet-x")).

    Returns
    -------
    BodyDefinition
        The validated definition (the registered one; registering it again is a no-op).

    Raises
    ------
    FieldError
        For an invalid definition; a DE421 name; a name registered (or catalogued) with
        another definition (naming the first field that differs); an SPK body whose NAIF id
        another registered kernel also holds.
    """
    d = parse(definition, where)
    with _LOCK:
        _check(name, d, tuple(where))
        _REGISTRY.setdefault(_key(name), (name, d))
    return d


def register_all(bodies: dict | None, where: tuple = ("bodies",)) -> None:
    """register() each name -> definition of a `bodies` section (None or {}: nothing).

    Raises
    ------
    FieldError
        As register, at where + (name,).
    """
    if not bodies:
        return
    if not isinstance(bodies, dict):
        raise FieldError(f"{schema.path_of(where)}: must be a mapping of name -> body",
                         tuple(where))
    for name, definition in bodies.items():
        register(name, definition, tuple(where) + (name,))


def record_bodies(record: dict) -> dict:
    """The `bodies` section a two-body solution record carries: its own "bodies" (single-leg
    records) or its problem_definition's (chain records); {} without."""
    if not isinstance(record, dict):
        return {}
    found = record.get("bodies")
    if found is None and isinstance(record.get("problem_definition"), dict):
        found = record["problem_definition"].get("bodies")
    return found or {}


def registered(name: str) -> BodyDefinition | None:
    """The definition registered under `name` (None if none)."""
    with _LOCK:
        found = _REGISTRY.get(_key(name))
    return None if found is None else found[1]


def definition_of(name: str) -> BodyDefinition | None:
    """A registered or catalogued body's definition; None for a DE421 body, a catalogued
    body without elements, or an unknown name."""
    if _key(name) in de421.BODIES:
        return None
    found = registered(name)
    return found if found is not None else _catalogued(name)[1]


def known(name) -> bool:
    """Whether body_state knows `name`: a DE421 body, a catalogued small body or a registered
    body (False for a non-string)."""
    return isinstance(name, str) and (_key(name) in de421.BODIES or registered(name) is not None
                                      or _catalogued(name)[0])


def body_state(name: str, t_mjd2000: float):
    """Heliocentric ICRF r [km], v [km/s], a [km/s^2] of a body at t [MJD2000, TDB].

    Parameters
    ----------
    name : str
        A DE421 body ("earth", "mars", ...), a catalogued small body ("apophis", "1991 VG")
        or a registered body; case-insensitive.
    t_mjd2000 : float
        The epoch.

    Raises
    ------
    EpochOutOfRange
        Outside the body's coverage (DE421's span, 100 years from elements, the kernel's).
    ValueError
        For a catalogued body without elements.
    KeyError
        For an unknown name.
    """
    if _key(name) in de421.BODIES:
        return de421.planet_state(name, t_mjd2000)
    found = registered(name)
    if found is not None:
        return state_of(found, t_mjd2000, name)
    catalogued, d = _catalogued(name)
    if catalogued:
        if d is None:
            raise ValueError(f"small body {name!r} has no elements in small_bodies.json")
        return state_of(d, t_mjd2000, name)
    raise KeyError(f"body {name!r} is neither a DE421 body ({sorted(de421.BODIES)}), a "
                   "catalogued small body (small_bodies.json) nor one a problem declares "
                   "(its definition's bodies section)")


def coverage(body) -> list:
    """[(lo, hi)] MJD2000 where body_state gives the body's states.

    Parameters
    ----------
    body : str or BodyDefinition
        A name (DE421: its span) or a definition (coverage_of).

    Raises
    ------
    KeyError
        For an unknown name.
    ValueError
        For a catalogued body without elements.
    """
    if isinstance(body, BodyDefinition):
        return coverage_of(body)
    if _key(body) in de421.BODIES:
        return [de421.ephemeris().span_mjd2000]
    d = definition_of(body)
    if d is None:
        if _catalogued(body)[0]:
            raise ValueError(f"small body {body!r} has no elements in small_bodies.json")
        raise KeyError(f"unknown body {body!r}")
    return coverage_of(d)


def check_span(body, t_lo: float, t_hi: float, name: str | None = None) -> None:
    """EpochOutOfRange unless [t_lo, t_hi] MJD2000 lies inside one interval of the body's
    coverage (see coverage).

    Parameters
    ----------
    body : str or BodyDefinition
        The body by name, or its definition.
    t_lo, t_hi : float
        The span [MJD2000, TDB].
    name : str, optional
        The body's name for the message (default: body if it is a name).
    """
    label = name or (body if isinstance(body, str) else "body")
    intervals = coverage(body)
    if any(lo <= t_lo and t_hi <= hi for lo, hi in intervals):
        return
    where = ", ".join(f"[{lo:.1f}, {hi:.1f}]" for lo, hi in intervals) or "nothing"
    if isinstance(body, BodyDefinition):
        d = body
    elif _key(body) in de421.BODIES:
        d = None
    else:
        d = definition_of(body)
    if d is not None and d.elements is not None:
        what = (f"more than {MAX_PROPAGATION_DAYS:.0f} days from the element epoch "
                f"(MJD2000 {d.elements.epoch_as_mjd2000}; states in {where})")
    elif d is not None:
        what = f"outside the kernel's coverage of NAIF id {d.spk.naif_id} ({where} MJD2000)"
    else:
        what = f"outside DE421's span ({where} MJD2000)"
    raise EpochOutOfRange(f"{label!r} is needed at [{t_lo:.1f}, {t_hi:.1f}] MJD2000, {what}")
