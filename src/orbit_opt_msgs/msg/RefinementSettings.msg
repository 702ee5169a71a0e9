bool enabled
uint32 nelder_mead_max_iterations
float64 shooting_tolerance       # residual norm target of the shooting polish
float64 integration_tolerance
uint32 candidates                # distinct DE individuals polished per restart
float64 accept_j_mod             # refined unit-costate J_mod at or below this counts as an extremal
