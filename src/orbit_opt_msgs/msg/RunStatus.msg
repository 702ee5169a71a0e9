string run_id
string problem
string[] overrides  # the run's overrides of `problem`, in order
string state        # queued | running | waiting_for_evaluators | refining | done | cancelled | failed
uint32 generation
uint64 evaluations
# the DE's best cost so far: J_mod for paper 000 ("mee"); for paper 001's dynamics the cost of
# its multistep DE, minus the energy-optimal m_f [kg]
float64 best_j_mod
float64 elapsed_s
string dynamics     # "mee" | "two_body_cartesian" | "cr3bp"
