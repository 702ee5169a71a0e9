"""Physical constants and unit conversions shared by every package, each with its source.

A constant that belongs to one model stays with it: paper 000's distance unit
(equinoctial.units.DU_KM), DE421's own GM of the Sun and AU (ephemeris.de421), the Earth-Moon
CR3BP's mu and length unit (cr3bp.earth_moon).
"""
DAY_S = 86400.0                  # s per day (the ephemerides' TDB days)
MJD2000_JD = 2451544.5           # JD of MJD2000 0.0 (2000-01-01 00:00 TDB)
AU_KM = 149597870.7              # astronomical unit, IAU 2012 Resolution B2
G0_M_S2 = 9.80665                # standard gravity (CGPM 1901): exhaust velocity = Isp g0
MU_EARTH_KM3_S2 = 398600.4415    # Earth GM (JGM-3 / EGM96), paper 000's mu
R_EARTH_KM = 6378.137            # Earth equatorial radius, WGS-84 (GTO perigee, GTOC3 r_p)
