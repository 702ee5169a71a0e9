# A flyby chain: leave the Earth, fly by the near-Earth asteroid 2000 SG344 (a catalogued
# small body; position matched, velocity free), and come back to a rendezvous with the Earth.
# Every field is described, with its default, in docs/problem-files.md.
dynamics: two_body_cartesian
name: earth-flyby-chain
description: Earth - 2000 SG344 flyby - Earth, 1500 kg, 0.3 N, 2500 s
definition:
  nodes:
    - {type: departure, body: earth, vinf_km_s: 1.0}
    - {type: flyby, body: 2000 SG344}
    - {type: rendezvous, body: earth}
  spacecraft: {m0_kg: 1500.0, thrust_n: 0.3, isp_s: 2500.0}
  t0_bounds_mjd2000: [10000.0, 10400.0]
  tof_bounds_days: [[100.0, 400.0], [100.0, 400.0]]   # Earth -> flyby, flyby -> Earth
  m_f_bounds_kg: [500.0, 1500.0]
