# A transfer of your own in paper 000's dynamics (Earth-centred equinoctial elements): from a
# 28.5 deg, 7000 km parking orbit up to a 10 000 km orbit at 60 deg, with a 1 kN thruster.
# Every field is described, with its default, in docs/problem-files.md.
dynamics: mee
name: leo-plane-change
description: 7000 km at 28.5 deg to 10000 km at 60 deg, 1000 N, 3000 kg
initial_orbit: {a_km: 7000.0, e: 0.001, i_deg: 28.5, raan_deg: 40.0, argp_deg: 0.0}
final_orbit: {a_km: 10000.0, e: 0.0, i_deg: 60.0, raan_deg: 40.0}
spacecraft:
  max_thrust_n: 1000.0
  initial_mass_kg: 3000.0
  exhaust_velocity_m_s: 3922.6     # c = Isp g0 (Isp 400 s)
bounds:                            # the DE's box over chi (paper 000 eq. 26)
  lambda1_0: [-1.0, 1.0]           # initial costates, canonical units
  lambda2_0: [-1.0, 1.0]
  lambda3_0: [-1.0, 1.0]
  lambda4_0: [-1.0, 1.0]
  lambda5_0: [-1.0, 1.0]
  lambda7_0: [-10.0, 10.0]
  x6_0_rad: [-3.141592653589793, 3.141592653589793]   # departure true longitude [rad]
  tf_s: [10000.0, 25000.0]         # time of flight [s]
method: auto                       # continuation, then the DE route if that finds no extremal
