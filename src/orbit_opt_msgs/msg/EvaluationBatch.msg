# Manager -> evaluator: rows of chi to evaluate (row-major, n_params columns).
string run_id
uint32 generation
uint32 batch_id
uint32[] indices
uint32 n_params
float64[] parameters
