"""The catalogued small bodies (small_bodies.json, each entry with its source).

Each entry's `elements` is a body definition's elements section (bodies.Elements, the same
schema as a problem's `bodies.<name>.elements`), validated and propagated by the same code
as a user's elements (bodies.elements_state): heliocentric osculating, J2000 ecliptic
(frame "ecliptic_j2000": rotated into the ICRF of the planetary ephemeris by the IAU 1976
obliquity 84381.448 arcsec, the value JPL Horizons uses for its "IAU76/J2000" ecliptic).
Propagation is two-body with the GM the source used for the elements (mu_au3_d2), in the
source's AU (au_km, default the IAU 2012 149597870.7 km; the GTOC5 data use 1.49597870691e8
km): a two-body fit is only consistent with the mu it was fitted with. Epochs MJD2000 = JD -
2451544.5 (TDB). Units out: km, km/s, km/s^2 (day = 86400 s). The other keys of an entry
(designation, source, note, check values) document it.
"""
from __future__ import annotations

import json
import os
from functools import lru_cache

from orbit_opt.constants import AU_KM  # noqa: F401  (the default AU, re-exported)
from orbit_opt.ephemeris import bodies
from orbit_opt.ephemeris.bodies import MAX_PROPAGATION_DAYS, BodyDefinition, ecliptic_to_icrf  # noqa: F401  (re-exported)

_PATH = os.path.join(os.path.dirname(__file__), "small_bodies.json")


@lru_cache(maxsize=1)
def catalogue() -> dict:
    """small_bodies.json as plain data (read once)."""
    with open(_PATH) as fh:
        return json.load(fh)


def known(name: str) -> bool:
    """Whether `name` is catalogued (case-insensitive), with elements or not."""
    return isinstance(name, str) and name.lower() in {k.lower() for k in catalogue()["bodies"]}


def _entry(name: str) -> dict:
    for k, v in catalogue()["bodies"].items():
        if k.lower() == name.lower():
            return v
    raise KeyError(f"small body {name!r} not in small_bodies.json")


# The entries' definitions, parsed once per catalogue object (tests may swap the catalogue)
_PARSED: tuple = (None, {})


def _definitions() -> dict:
    global _PARSED
    cat = catalogue()
    if _PARSED[0] is not cat:
        if cat.get("obliquity_arcsec", bodies.OBLIQUITY_ARCSEC) != bodies.OBLIQUITY_ARCSEC:
            raise ValueError("small_bodies.json: obliquity_arcsec differs from the frame "
                             f"ecliptic_j2000's {bodies.OBLIQUITY_ARCSEC}")
        parsed = {}
        for k, ent in cat["bodies"].items():
            el = ent.get("elements")
            parsed[k.lower()] = None if el is None else bodies.parse(
                {"elements": el}, ("small_bodies.json", k))
        _PARSED = (cat, parsed)
    return _PARSED[1]


def definition(name: str) -> BodyDefinition | None:
    """The catalogued body's definition (elements form); None when the catalogue lists it
    without elements.

    Raises
    ------
    KeyError
        For a name not in small_bodies.json.
    """
    _entry(name)
    return _definitions()[name.lower()]


def state(name: str, t_mjd2000: float):
    """Heliocentric ICRF r [km], v [km/s], a [km/s^2] of a catalogued small body.

    Raises
    ------
    KeyError
        Not in small_bodies.json.
    ValueError
        Listed without elements.
    EpochOutOfRange
        More than MAX_PROPAGATION_DAYS from the element epoch.
    """
    ent = _entry(name)
    d = definition(name)
    if d is None:
        raise ValueError(f"small body {name!r} has no elements in small_bodies.json "
                         f"({ent.get('source', 'no source')})")
    return bodies.state_of(d, t_mjd2000, name)


bodies.use_catalogue(known, definition)   # body_state and the registry look names up here
