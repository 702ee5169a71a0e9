# Modified equinoctial elements (Walker et al.), paper 000 eqs. (1)-(2), plus mass ratio.
# x1 = p [DU], x2 = e cos(RAAN+argp), x3 = e sin(RAAN+argp),
# x4 = tan(i/2) cos RAAN, x5 = tan(i/2) sin RAAN, x6 = true longitude [rad], x7 = m/m0.
float64 x1_p_du
float64 x2
float64 x3
float64 x4
float64 x5
float64 x6_rad
float64 x7
