"""Paper 001 two-body interplanetary problems (section 4) and their free-epoch optimisation.

  problem.InterplanetaryProblem, earth_mars()   validated problem data
  free_epoch.EpochEvaluator / optimise          NLP over (t0, TOF) with costate gradients
  free_epoch.cheap_models                       energy model vs fuel optimum on a grid
  store.solution_record / save / load           the stored-solution format
  multileg.chain_problem / solve_at / optimise   chains of Table 1 nodes: chi, route, NLP
  cases.builtin_p001()                           the paper 001 two-body problems
  leg_shooting, leg_route                        one leg: single shooting, the paper's route
  chain_shooting, chain_route                    a chain: multiple shooting, the route
  request                                        the problem as the pipeline carries it
  work                                           its row and job kinds for the pipeline
"""
from orbit_opt.interplanetary.problem import (
                                              InterplanetaryProblem,
                                              Node,
                                              ProblemError,
                                              Spacecraft,
                                              earth_mars,
)

__all__ = ["InterplanetaryProblem", "Node", "ProblemError", "Spacecraft", "earth_mars"]
