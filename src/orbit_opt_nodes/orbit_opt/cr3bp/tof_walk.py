"""The fuel start at p = 1 with a fallback along TOF (every CR3BP problem has chi[0] = TOF [TU]).

The energy law's thrust is unbounded, so an energy solution can ask more of the engine than
T_max gives; then the fuel start at p = 1 (LegSolver.fuel_from_energy) fails. A longer flight
lowers that demand. So when the fuel start fails at chi, the energy solution is walked along
TOF toward the problem's upper bound in equal steps (each a Newton solve of the energy problem
from the last one), and the fuel start is tried after each step; the first that converges
wins, at its TOF. Measured on the circular case's failing DE candidates (seeds 3, 4, 6, 7, two
each): 3 of 8 flew, at TOF 10.70-11.17 TU; 0 of 8 fly at their own chi
(docs/research-log/cr3bp-halo.md#fuel-start-along-tof-routes-before-restarts-and-the-nlps-iteration-limit-2026-12-15-third-session).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from orbit_opt.cr3bp.leg import CR3BPRouteOptions, LegSolver


@dataclass
class Flown:
    """fly()'s result: chi where the fuel start converged (chi[0] moved when walked), its
    p = 1 costates (None: nothing flew), and one (TOF [TU], energy converged, flew) per try."""
    chi: np.ndarray
    z: np.ndarray | None
    tries: list = field(default_factory=list)

    @property
    def walked(self) -> bool:
        return len(self.tries) > 1


def fly(problem, leg: LegSolver, chi, z_energy, opts: CR3BPRouteOptions) -> Flown:
    """The fuel start at chi from the energy costates z_energy (6), else along TOF to the
    upper bound in opts.tof_walk_steps equal steps (0: no walk). The energy family is
    followed by LegSolver.newton (hybr); the walk ends when a step loses it."""
    chi = np.array(chi, float)
    x0, xf, tof = problem.boundary(chi)
    z1 = leg.fuel_from_energy(x0, xf, tof, z_energy, opts)
    out = Flown(chi, z1, [(float(chi[0]), True, z1 is not None)])
    hi, steps = float(problem.upper()[0]), int(opts.tof_walk_steps)
    if z1 is not None or steps <= 0 or chi[0] >= hi:
        return out
    z = np.asarray(z_energy, float)
    for tof_k in np.linspace(chi[0], hi, steps + 1)[1:]:
        c = chi.copy()
        c[0] = tof_k
        x0, xf, tof = problem.boundary(c)
        z, _, ok, _ = leg.newton(x0, xf, tof, z, "energy", max_nfev=60)
        if not ok:
            out.tries.append((float(tof_k), False, False))
            break
        z1 = leg.fuel_from_energy(x0, xf, tof, z, opts)
        out.tries.append((float(tof_k), True, z1 is not None))
        if z1 is not None:
            out.chi, out.z = c, z1
            break
    return out
