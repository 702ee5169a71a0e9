string run_id
string problem
string state        # queued | running | waiting_for_evaluators | refining | done | cancelled | failed
uint32 generation
uint64 evaluations
float64 best_j_mod
float64 elapsed_s
