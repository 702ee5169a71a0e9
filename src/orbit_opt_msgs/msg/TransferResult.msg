uint8 STATUS_SUCCESS=0          # converged: residuals below the refinement target
uint8 STATUS_NOT_CONVERGED=1    # budget spent; best found returned
uint8 STATUS_CANCELLED=2
uint8 STATUS_FAILED=3           # error text says why
uint8 STATUS_INVALID_REQUEST=4
builtin_interfaces/Time stamp
string run_id
string problem
# the run's overrides of that problem ("de.seed=5", ...), in order: the problem the run solved
# is the catalogue's `problem` with these applied
string[] overrides
uint8 status
string error
float64 tf_s
float64 x7f
float64 j_mod
string[] residual_names
float64[] residuals
float64 h_f
uint32 powered_arcs
string[] parameter_names
float64[] parameters
Trajectory trajectory
uint64 evaluations
uint32 generations
float64 wall_time_s
string method          # the strategy that produced it: ihm | continuation (auto says which it ran)
# paper 001 problems: the stored-solution keys as JSON (m_f_kg, nodes, legs, switch times, ...)
string solution_json
