# A low-thrust rendezvous with an asteroid of your own, given by its osculating elements.
# "my-asteroid" is an illustrative orbit (not a catalogued object): replace its elements by
# your object's (e.g. from JPL's Small-Body Database), or give an SPK kernel instead:
#   my-asteroid: {spk: {path: kernels/my-asteroid.bsp, naif_id: 20099942}}
# Every field is described, with its default, in docs/problem-files.md.
dynamics: two_body_cartesian
name: earth-asteroid
description: Earth to a near-Earth asteroid of the user's own, 1500 kg, 0.33 N, 3800 s
definition:
  bodies:
    my-asteroid:
      elements:
        a_au: 1.15
        e: 0.12
        i_deg: 3.5
        raan_deg: 110.0
        argp_deg: 60.0
        mean_anomaly_deg: 20.0
        epoch_mjd2000: 9000.0          # TDB, days from 2000-01-01 12:00
        frame: ecliptic_j2000          # J2000 ecliptic, IAU 1976 obliquity (as Horizons)
        gm_km3_s2: 1.32712440018e11    # the GM the elements were fitted with (the Sun's)
  nodes:
    - {type: departure, body: earth, vinf_km_s: 0.5}   # launcher's hyperbolic excess [km/s]
    - {type: rendezvous, body: my-asteroid}
  spacecraft: {m0_kg: 1500.0, thrust_n: 0.33, isp_s: 3800.0}
  t0_bounds_mjd2000: [9000.0, 9400.0]   # departure epoch window (2024-08 to 2025-09)
  tof_bounds_days: [[200.0, 600.0]]     # one [lower, upper] per leg
  m_f_bounds_kg: [500.0, 1500.0]
