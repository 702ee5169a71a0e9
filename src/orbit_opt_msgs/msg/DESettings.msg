# Differential evolution settings (paper 000 section 4.2, Table 1).
# Zero / empty fields mean "use the problem's default".
uint32 population
float64 f
float64 cr
string strategy            # "best1exp" (DE/best/1/exp)
uint32 max_generations
float64 j_mod_tolerance
uint32 stagnation_window   # generations without improvement before stopping
int64 seed
float64 integration_tolerance
bool self_adaptive         # jDE adaptation of F and CR per individual (off = paper's fixed F, CR)
uint32 restarts            # independent DE runs (seed, seed+1, ...) whose polished bests form the archive
