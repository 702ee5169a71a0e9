"""orbit_opt: the ROS-free core for minimum-fuel low-thrust transfers.

Conventions: SI-derived units named in every field (km, km/s, kg, N, s, days, rad); epochs
MJD2000 (TDB); each dynamics keeps its own internal units (paper 000: DU = 6378.136 km and
mu = 1; paper 001: AU and the leg's mass, or the Earth-Moon CR3BP's L and TU) and converts at
its boundary. Docstrings cite the papers' equations: paper 000 (Romano et al., MEE indirect
heuristic method) and paper 001 (Rasotto et al., multi-step strategy).

Layout (each layer imports only from those below it; checked by .importlinter):

  strategies/        ihm, continuation (paper 000), multistep (paper 001); the Pipeline interface
  catalogue, views   the built-in problems by name; scenes and figures
  registry           every dynamics by name: its problem loader, row and job kinds, route
  equinoctial/       paper 000, dynamics "mee"
  interplanetary/    paper 001 section 4, dynamics "two_body_cartesian"
  cr3bp/             paper 001 section 5, dynamics "cr3bp"
  shooting/ propagation/ search/ verify/   machinery that knows no paper
  dynamics/ ephemeris/                     equations (heyoka expressions); DE421 and small bodies
  kinds, problem, solutions                the work contract, the shared problem parts, records
  constants, errors

The curated API below is loaded on first use, so that `import orbit_opt.constants` stays light.
"""
from __future__ import annotations

import importlib

_API = {
    # problems
    "builtin": "orbit_opt.catalogue", "builtin_names": "orbit_opt.catalogue",
    "any_problem_from_dict": "orbit_opt.registry", "load_problem_file": "orbit_opt.registry",
    "apply_overrides": "orbit_opt.problem", "ProblemError": "orbit_opt.errors",
    # solving in one process (the same numbers as the ROS pipeline)
    "solve_local": "orbit_opt.strategies", "LocalPipeline": "orbit_opt.strategies",
    "Outcome": "orbit_opt.strategies",
    # stored solutions
    "load_all": "orbit_opt.solutions", "stored": "orbit_opt.solutions",
}

__all__ = sorted(_API)


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'orbit_opt' has no attribute {name!r}")
