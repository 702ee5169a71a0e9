"""Built-in paper 001 two-body problems (section 4) with the chi bounds of the paper.

  paper001-earth-mars            4.1: v_inf0 0.2 km/s (free direction) -> Mars rendezvous
  paper001-earth-venus           4.2, Table 2: v_inf0 = 0, 4 free points, Venus rendezvous
  paper001-earth-apophis-earth   4.3, Table 3: v_inf0 2.5 km/s, Apophis flyby, Earth
                                 rendezvous (the paper says "returns to the Earth"; a
                                 rendezvous is assumed, see the notes field)

  paper001-gtoc3                 4.4, Table 4: GTOC3 sequence E-88-E-96-49-E (TAC), v_inf0
                                 0.5 km/s (free direction), three asteroid rendezvous with
                                 stays, an Earth gravity assist, Earth rendezvous, <= 10 years

GTOC3's asteroids (88 = 1991 VG, 96 = 2001 GP2, 49 = 2000 SG344) come from the GTOC5 data's
2010 elements (small_bodies.json names the source): the GTOC3 list itself was not available.
GTOC3 allows |v_inf0| <= 0.5 km/s; the chain fixes |v_inf0| = 0.5 km/s (the bound taken as
active: the departure multiplier nu > 0 at a solution says more v_inf would still help).
The Earth gravity assist's r_p,min is 6378.137 + 300 km (the brief's fallback: the GTOC3
rule was not available in a citable copy); its upper bound 1e6 km only closes the box.
Table 3 prints the departure bounds as 4518 (upper) / 5018 (lower) and t_EA as 100 / 300,
t_AE as 440 / 300: the pairs are read as [4518, 5018], [100, 300], [300, 440].
"""
from __future__ import annotations

from orbit_opt.constants import R_EARTH_KM
from orbit_opt.interplanetary.problem import InterplanetaryProblem, Node, earth_mars
from orbit_opt.interplanetary.request import TWO_BODY
from orbit_opt.spacecraft import Spacecraft

PAPER_SOLUTIONS = {
    "paper001-earth-mars": {"chi": [4260.62, 4735.1 - 4260.62], "m_f_kg": 1295.04},
    "paper001-earth-venus": {"chi": [2105.0, 347.6, 160.6, 68.4, 157.9, 257.8], "m_f_kg": 1290.3,
                             "energy_m_f_kg": 1285.4},
    "paper001-earth-apophis-earth": {"chi": [4672.19, 200.58, 438.68], "m_f_kg": 1432.0},
    # Table 4 in chi order (t0, TOFs E-88, 88-E, E-96, 96-49, 49-E, stays 88, 96, 49, r_p);
    # the paper prints no r_p: r_p,min is used (the NLP moves it)
    "paper001-gtoc3": {"chi": [6566.1, 580.0, 641.2, 440.8, 567.1, 682.1, 88.1, 320.0, 294.8,
                               6678.137], "m_f_kg": 1591.0, "tac_m_f_kg": 1647.0},
}

GTOC3_RP_MIN_KM = R_EARTH_KM + 300.0     # Earth equatorial radius + 300 km (see module doc)
GTOC3_MAX_MISSION_DAYS = 10 * 365.25


def earth_venus() -> InterplanetaryProblem:
    """Paper 001 section 4.2, Table 2: v_inf0 = 0, four free points, rendezvous with Venus.

    Returns
    -------
    InterplanetaryProblem
        "paper001-earth-venus": 1500 kg, 0.33 N, 3800 s, t0 in [2000, 2110] MJD2000, five
        legs with Table 2's TOF bounds [d].
    """
    return InterplanetaryProblem(
        name="paper001-earth-venus",
        nodes=(Node("departure", "earth", 0.0),) + tuple(Node("free_point", None) for _ in range(4))
        + (Node("rendezvous", "venus"),),
        spacecraft=Spacecraft(m0_kg=1500.0, thrust_n=0.33, isp_s=3800.0),
        t0_bounds_mjd2000=(2000.0, 2110.0),
        tof_bounds_days=((280.0, 380.0), (130.0, 190.0), (30.0, 100.0), (110.0, 200.0),
                         (250.0, 300.0)),
        m_f_bounds_kg=(500.0, 1500.0),
        notes="Paper Table 2: t0 2105, legs 347.6 160.6 68.4 157.9 257.8 d, m_f 1290.3 kg "
              "(energy 1285.4 kg). Free-point times do not change the optimum (dJ/dt_i = 0).")


def earth_apophis_earth() -> InterplanetaryProblem:
    """Paper 001 section 4.3, Table 3: v_inf0 2.5 km/s, Apophis flyby, Earth rendezvous.

    Returns
    -------
    InterplanetaryProblem
        "paper001-earth-apophis-earth": 1500 kg, 0.3 N, 2500 s, t0 in [4518, 5018] MJD2000,
        TOFs in [100, 300] and [300, 440] d (module docstring: Table 3's pairs).
    """
    return InterplanetaryProblem(
        name="paper001-earth-apophis-earth",
        nodes=(Node("departure", "earth", 2.5), Node("flyby", "apophis"),
               Node("rendezvous", "earth")),
        spacecraft=Spacecraft(m0_kg=1500.0, thrust_n=0.3, isp_s=2500.0),
        t0_bounds_mjd2000=(4518.0, 5018.0),
        tof_bounds_days=((100.0, 300.0), (300.0, 440.0)),
        m_f_bounds_kg=(500.0, 1500.0),
        notes="Paper Table 3 (bounds printed upside down): 4672.19, 200.58, 438.68 d, m_f 1432 "
              "kg, no thrust before the flyby. Return to Earth modelled as a rendezvous. "
              "Apophis from 2021 JPL elements, Kepler-propagated (no perturbations).")


def gtoc3() -> InterplanetaryProblem:
    """Paper 001 section 4.4, Table 4: GTOC3's E-88-E-96-49-E sequence.

    Returns
    -------
    InterplanetaryProblem
        "paper001-gtoc3": 2000 kg, 0.15 N, 3000 s, |v_inf0| = 0.5 km/s, three asteroid
        rendezvous with stays in [60, 440] d, an Earth gravity assist with r_p >= 6678.137 km,
        mission <= 10 years.
    """
    stay = (60.0, 440.0)
    return InterplanetaryProblem(
        name="paper001-gtoc3",
        nodes=(Node("departure", "earth", 0.5), Node("rendezvous", "1991 VG", stay_bounds_days=stay),
               Node("gravity_assist", "earth", rp_bounds_km=(GTOC3_RP_MIN_KM, 1.0e6)),
               Node("rendezvous", "2001 GP2", stay_bounds_days=stay),
               Node("rendezvous", "2000 SG344", stay_bounds_days=stay),
               Node("rendezvous", "earth")),
        spacecraft=Spacecraft(m0_kg=2000.0, thrust_n=0.15, isp_s=3000.0),
        t0_bounds_mjd2000=(6000.0, 6800.0),
        tof_bounds_days=((180.0, 580.0), (400.0, 800.0), (180.0, 580.0), (180.0, 580.0),
                         (500.0, 900.0)),
        m_f_bounds_kg=(500.0, 2000.0),
        max_mission_days=GTOC3_MAX_MISSION_DAYS,
        notes="Paper Table 4: t0 6566.1, E-88 580, stay 88.1, 88-E 641.2, E-96 440.8, stay "
              "320.0, 96-49 567.1, stay 294.8, 49-E 682.1 d, m_f ~1591 kg (TAC 1647 kg). "
              "Asteroids from GTOC5 2010 elements, Kepler-propagated (no perturbations); "
              "|v_inf0| = 0.5 km/s; Earth GA r_p >= 6678.137 km; mission <= 10 years.")


def builtin_p001() -> list:
    """The paper 001 two-body problems with their chi bounds.

    Returns
    -------
    list of InterplanetaryProblem
        Earth-Mars, Earth-Venus, Earth-Apophis-Earth, GTOC3.
    """
    return [earth_mars(), earth_venus(), earth_apophis_earth(), gtoc3()]


def by_name(name: str) -> InterplanetaryProblem:
    """A built-in paper 001 two-body problem by name, with or without the "paper001-" prefix.

    Parameters
    ----------
    name : str
        E.g. "paper001-gtoc3" or "gtoc3".

    Returns
    -------
    InterplanetaryProblem
        The problem.

    Raises
    ------
    KeyError
        For an unknown name.
    """
    for pb in builtin_p001():
        if pb.name == name or pb.name == f"paper001-{name}":
            return pb
    raise KeyError(f"no built-in problem {name!r}")


def catalogue_entries() -> list[dict]:
    """Paper 001's two-body cases as catalogue dicts (request.two_body_from_dict's input).

    Returns
    -------
    list of dict
        name, definition (InterplanetaryProblem.to_dict()), description and dynamics per case.
    """
    return [dict(name=d.name, definition=d.to_dict(), description=f"Paper 001: {d.notes}",
                 dynamics=TWO_BODY) for d in builtin_p001()]
