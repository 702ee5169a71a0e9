# Evaluator -> manager. status per individual: see orbit_opt.propagate.Status.
string run_id
uint32 generation
uint32 batch_id
string evaluator
uint32[] indices
float64[] j_mod
uint32 n_residuals
float64[] residuals
int32[] status
float64 compute_s          # wall time of the request in the evaluator [s]
float64 cpu_s              # CPU time of the thread that computed it [s]: unaffected by other
                           # processes on the same cores, so the manager can size requests
# per-row outputs of kinds other than j_mod (row-major, n_values columns)
uint32 n_values
float64[] values
