"""Time and frame conventions of an exported transfer.

Epochs are integer nanoseconds of TDB since 2000-01-01T00:00:00 TDB (MJD2000 0.0), so that
sums of an epoch and an elapsed time, and their ISO text, are exact (a float MJD2000 near
5000 d resolves only ~0.1 us). TDB days are 86400 s: there are no leap seconds to handle.

Frames, by dynamics (FRAMES; the first of each is the default):

- "mee" (paper 000): EME2000, Earth-centred. Paper 000 states its orbits in an Earth-centred
  inertial frame without naming one; EME2000 is the label we give it.
- "two_body_cartesian" (paper 001 section 4): ICRF, Sun-centred, the frame of DE421 and of
  the records; or EME2000, the same states rotated by the frame bias (frame_bias_matrix,
  ~23 mas: ~17 km at 1 AU).
- "cr3bp" (paper 001 section 5): "inertial" is Earth-centred with the synodic axes frozen at
  the departure epoch (x from the Earth to the Moon, z along their angular velocity); the
  Moon moves on a circle of radius L at the constant rate 1 rad/TU. Not a SANA frame, so its
  REF_FRAME is the name EARTH_MOON_INERTIAL_T0 and COMMENT lines define it. "synodic" is the
  rotating frame itself (barycentric, L and TU scaled to km and s), written as CSV only: an
  OEM reader would take any frame for an inertial one.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import date, timedelta

import numpy as np

NS_PER_S = 10 ** 9
NS_PER_DAY = 86400 * NS_PER_S
MJD2000_DATE = date(2000, 1, 1)          # MJD2000 0.0 = 2000-01-01T00:00:00 TDB
DEFAULT_EPOCH = "2000-01-01T12:00:00"    # J2000.0 TDB: t = 0 of a problem without a calendar

_ISO = re.compile(r"^(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2})(?:\.(\d{1,9}))?$")

# The frame bias of the J2000 mean equator and equinox (EME2000) from the ICRS (IERS
# Conventions 2003 section 5.4.4; SOFA iauBi00/iauBp00): the pole offsets xi0 = dpsi_b sin
# eps0 (-16.617 mas) and eta0 = deps_b, the RA origin offset dalpha0
_ARCSEC = math.pi / (180.0 * 3600.0)
EPS0_RAD = 84381.448 * _ARCSEC              # J2000 obliquity (IAU 1980), as SOFA's bias uses
XI0_RAD = -0.041775 * _ARCSEC * math.sin(EPS0_RAD)
ETA0_RAD = -0.0068192 * _ARCSEC
DALPHA0_RAD = -0.0146 * _ARCSEC


class ExportError(ValueError):
    """A record, run log or option that cannot be exported; the message names what."""


@dataclass(frozen=True)
class Frame:
    """One export frame of one dynamics.

    Parameters
    ----------
    key : str
        The name the CLI's --frame takes ("eme2000", "icrf", "inertial", "synodic").
    ref_frame : str
        OEM REF_FRAME and the CSV's frame column.
    center : str
        OEM CENTER_NAME and the CSV's center column.
    oem : bool
        Whether an OEM may be written in this frame (inertial frames only).
    comments : tuple of str
        What the frame is, for COMMENT lines where it is not a standard one.
    """
    key: str
    ref_frame: str
    center: str
    oem: bool = True
    comments: tuple = ()


FRAMES = {
    "mee": (Frame("eme2000", "EME2000", "EARTH", comments=(
        "Frame: paper 000 gives its orbits in an unnamed Earth-centred inertial frame; it is "
        "labelled EME2000 here.",)),),
    "two_body_cartesian": (
        Frame("icrf", "ICRF", "SUN", comments=(
            "Frame: ICRF axes, those of JPL DE421; heliocentric states as in the solution "
            "record.",)),
        Frame("eme2000", "EME2000", "SUN", comments=(
            "Frame: EME2000, the record's ICRF states rotated by the frame bias of IERS "
            "Conventions 2003 (SOFA iauBp00: xi0 -16.617 mas, eta0 -6.8192 mas, dalpha0 "
            "-14.6 mas).",))),
    "cr3bp": (
        Frame("inertial", "EARTH_MOON_INERTIAL_T0", "EARTH", comments=(
            "Frame: REF_FRAME EARTH_MOON_INERTIAL_T0 is not a SANA frame. It is Earth-centred "
            "and inertial, with the axes of the CR3BP synodic frame at the departure epoch (x "
            "from the Earth to the Moon, z along the Earth-Moon angular velocity); the Moon "
            "moves on a circle of radius L at the constant rate 1 rad/TU. With t from "
            "departure and r_Earth = (-mu, 0, 0): r_I = Rz(t/TU) (r_syn - r_Earth) L, v_I = "
            "Rz(t/TU) (v_syn + z x (r_syn - r_Earth)) L/TU.",)),
        Frame("synodic", "EARTH_MOON_SYNODIC", "EARTH-MOON BARYCENTER", oem=False, comments=(
            "Frame: EARTH_MOON_SYNODIC, the rotating CR3BP frame, barycentric, x from the "
            "Earth to the Moon; velocities relative to the rotating axes.",))),
}


def frame_of(dynamics: str, key: str | None) -> Frame:
    """The export frame `key` of a dynamics (None: its default, FRAMES' first).

    Parameters
    ----------
    dynamics : str
        "mee", "two_body_cartesian" or "cr3bp".
    key : str or None
        A Frame.key, case-insensitive.

    Returns
    -------
    Frame

    Raises
    ------
    ExportError
        For an unknown dynamics or a frame it does not offer (the message lists them).
    """
    if dynamics not in FRAMES:
        raise ExportError(f"dynamics: unknown {dynamics!r}; expected one of "
                          f"{', '.join(FRAMES)}")
    frames = FRAMES[dynamics]
    if key is None:
        return frames[0]
    for f in frames:
        if f.key == key.lower():
            return f
    raise ExportError(f"frame: {key!r} is not a frame of {dynamics} transfers; expected one of "
                      f"{', '.join(f.key for f in frames)}")


# ---- epochs -------------------------------------------------------------------------------

def ns_from_mjd2000(t_mjd2000: float) -> int:
    """TDB nanoseconds since MJD2000 0.0 of an epoch t [MJD2000 days, TDB]."""
    day = math.floor(t_mjd2000)
    return int(day) * NS_PER_DAY + round((t_mjd2000 - day) * NS_PER_DAY)   # frac exact


def ns_from_iso(text: str) -> int:
    """TDB nanoseconds since MJD2000 0.0 of an ISO epoch "YYYY-MM-DDThh:mm:ss[.f]" (TDB).

    Raises
    ------
    ExportError
        When the text is not such an epoch (up to 9 decimals of the second).
    """
    m = _ISO.match(text.strip())
    if not m:
        raise ExportError(f"epoch: {text!r} is not YYYY-MM-DDThh:mm:ss[.fffffffff]")
    y, mo, d, hh, mm, ss = (int(g) for g in m.groups()[:6])
    try:
        day = (date(y, mo, d) - MJD2000_DATE).days
    except ValueError as exc:
        raise ExportError(f"epoch: {text!r}: {exc}") from None
    if hh > 23 or mm > 59 or ss > 59:
        raise ExportError(f"epoch: {text!r}: time of day out of range")
    frac = int((m.group(7) or "0").ljust(9, "0"))
    return day * NS_PER_DAY + ((hh * 60 + mm) * 60 + ss) * NS_PER_S + frac


def iso_from_ns(ns: int) -> str:
    """"YYYY-MM-DDThh:mm:ss.fffffffff" (TDB) of an epoch in TDB ns since MJD2000 0.0."""
    day, rest = divmod(int(ns), NS_PER_DAY)
    sec, frac = divmod(rest, NS_PER_S)
    d = MJD2000_DATE + timedelta(days=day)
    return f"{d.isoformat()}T{sec // 3600:02d}:{sec // 60 % 60:02d}:{sec % 60:02d}.{frac:09d}"


def elapsed_ns(t_s) -> list[int]:
    """Elapsed seconds as integer nanoseconds (rounded)."""
    return [round(float(t) * NS_PER_S) for t in np.atleast_1d(t_s)]


# ---- rotations ----------------------------------------------------------------------------

def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def frame_bias_matrix() -> np.ndarray:
    """B with x_EME2000 = B x_ICRF: Rx(-eta0) Ry(xi0) Rz(dalpha0), rotations of the axes
    (SOFA's iauBp00 rb)."""
    return _rx(-ETA0_RAD) @ _ry(XI0_RAD) @ _rz(DALPHA0_RAD)


def synodic_to_inertial(theta_rad, r, v, mu: float):
    """CR3BP synodic states -> the Earth-centred frame with the synodic axes at theta = 0
    (nondimensional, L and L/TU).

    Parameters
    ----------
    theta_rad : array (n,)
        The synodic frame's angle from its departure orientation: t [TU] from departure.
    r, v : array (n, 3)
        Barycentric synodic position [L] and velocity relative to the rotating axes [L/TU].
    mu : float
        The mass parameter (the Earth at x = -mu).

    Returns
    -------
    r_in, v_in : array (n, 3)
        Earth-centred inertial position [L] and velocity [L/TU].
    """
    rho = np.asarray(r, float) - np.array([-mu, 0.0, 0.0])
    w = np.asarray(v, float) + np.column_stack([-rho[:, 1], rho[:, 0], np.zeros(len(rho))])
    return rotate_z(theta_rad, rho), rotate_z(theta_rad, w)


def rotate_z(theta_rad, vec) -> np.ndarray:
    """Each row of vec (n, 3) turned by its angle theta (n,) about z (active rotation)."""
    th = np.asarray(theta_rad, float)
    c, s = np.cos(th), np.sin(th)
    x = np.asarray(vec, float)
    return np.column_stack([c * x[:, 0] - s * x[:, 1], s * x[:, 0] + c * x[:, 1], x[:, 2]])
