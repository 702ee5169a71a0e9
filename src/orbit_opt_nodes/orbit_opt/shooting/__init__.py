"""Machinery shared by every dynamics (two-body MEE/Cartesian legs and chains, CR3BP legs):
Newton solves of shooting residuals, the smoothing continuation to bang-bang, and the
parametric NLP over chi along a tracked family of extremals. A dynamics brings only its
propagator, its boundary conditions and its unknowns."""
