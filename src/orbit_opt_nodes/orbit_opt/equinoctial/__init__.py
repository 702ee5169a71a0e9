"""Paper 000 (Romano et al.): minimum-fuel Earth-orbit transfers in modified equinoctial
elements by the indirect heuristic method, dynamics "mee".

  problem      Problem, its settings and validation (chi = PARAMETER_NAMES, section 5)
  cases        the paper's cases for the catalogue (Table 2, Table 6)
  elements     classical <-> MEE <-> Cartesian
  cost         J_mod of eq. (31) and its variants (TransferEvaluator); batch_cost its SIMD path
  refine       Nelder-Mead + shooting polish of a DE best (section 4.2)
  campaign     DE restarts -> refinement -> archive; archive: the distinct extremals
  min_time     minimum-time extremals and the min-fuel families that leave them
  families     fixed-time shooting and continuation in t_f and thrust
  fixed_structure  shooting with the switching structure fixed
  trajectory   dense samples for figures and messages
  store        the stored-solution records; work: the row and job kinds for the pipeline
"""
