# A halo-to-halo transfer of your own in the Earth-Moon CR3BP: from a southern L2 halo back to
# a northern L1 halo of another amplitude. Phase bounds left out are derived: one period of
# each halo. Every field is described, with its default, in docs/problem-files.md.
dynamics: cr3bp
name: halo-l2-to-l1
description: L2 south halo (A_z 10000 km) to L1 north halo (A_z 6000 km), 1000 kg, 0.5 N
definition:
  type: halo_to_halo
  spacecraft: {m0_kg: 1000.0, thrust_n: 0.5, isp_s: 3000.0}
  departure: {libration_point: L2, az_km: 10000.0, branch: south}
  arrival: {libration_point: L1, az_km: 6000.0, branch: north}
  tof_days: [5.0, 35.0]            # time of flight bounds [days]
