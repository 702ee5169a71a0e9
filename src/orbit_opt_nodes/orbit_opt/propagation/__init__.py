"""Compiled propagation of the indirect systems, with exact switching events (heyoka).

Sibling modules per coordinate set: `equinoctial` (+ `equinoctial_batch`, SIMD lanes) for paper
000's MEE system, `cartesian` for paper 001's two-body and CR3BP legs. The `*_integrators`
modules build each compiled integrator once per process and cache it on disk across
processes. Knows no paper's problem types.
"""
