"""Paper 001 section 5.5's Earth-Moon CR3BP cases for the catalogue, with the search
settings measured to reach their optima."""
from __future__ import annotations

import math

from orbit_opt.cr3bp.request import CR3BP


def _halo(point: str) -> dict:
    """The paper's A_z = 8000 km halo about `point` (north branch)."""
    return dict(libration_point=point, az_km=8000.0, branch="north")


def catalogue_entries() -> list[dict]:
    """Paper 001 section 5.5's Earth-Moon cases from their search spaces (no first guess),
    as catalogue dicts (cr3bp.request.cr3bp_from_dict's input).

    The definitions give what the paper's tables give; the halo phase bounds the tables set
    to one period [0, T_h] of their halo (Tables 5, 7, 9), and Table 7's tau_s box [0, tau_max],
    are left out, so they are derived from the definition as it stands (after any override,
    e.g. of the halo).

    Returns
    -------
    list of dict
        name, definition (cr3bp.definition's schema), dynamics "cr3bp", the search settings
        measured to reach the optimum, and a description, for L1 -> L2 halo, circular -> L1
        halo and GTO -> L1 halo.
    """
    # Table 9: 1000 kg, 0.5 N, 3000 s, L1 -> L2 8000 km, TOF [5, 35] d, tau_h1 and tau_h2 in
    # [0, T_h] (derived)
    l1l2 = dict(type="halo_to_halo", name="paper001-l1halo-l2halo",
                spacecraft=dict(m0_kg=1000.0, thrust_n=0.5, isp_s=3000.0),
                departure=_halo("L1"), arrival=_halo("L2"), tof_days=[5.0, 35.0])
    # Table 5: 1500 kg, 0.33 N, 3800 s, r0 125 000 km, TOF [30, 50] d, tau_h in [0, T_h]
    # (derived); Omega, i, theta over their whole ranges (given: they depend on nothing)
    circ = dict(type="circular_to_halo", name="paper001-circular-l1halo",
                spacecraft=dict(m0_kg=1500.0, thrust_n=0.33, isp_s=3800.0), r0_km=125000.0,
                arrival=_halo("L1"), tof_days=[30.0, 50.0], omega_bounds=[0.0, 2.0 * math.pi],
                inc_bounds=[-math.pi / 2, math.pi / 2], theta_bounds=[0.0, 2.0 * math.pi])
    # Table 7: 1000 kg, 0.5 N, 3000 s, GTO perigee 400 km (apogee: the GEO radius), TOF
    # [10, 35] d, tau_s in [0, tau_max = 18.39 TU] and tau_h in [0, T_h] (both derived), 4
    # shooting segments. omega in chi, over [0, 2 pi]: the paper fixes it after step (1) (the
    # energy of an 18.39 TU spiral), but the leg after a shorter spiral wants another omega;
    # with it in chi the pipeline reached 909.14 kg against 902.12-902.50 kg with step (1)'s
    # (docs/results/paper001.md, CR3BP). omega_in_chi=false gives the paper's step (1).
    gto = dict(type="gto_to_halo", name="paper001-gto-l1halo",
               spacecraft=dict(m0_kg=1000.0, thrust_n=0.5, isp_s=3000.0),
               departure=dict(type="gto", perigee_altitude_km=400.0, apogee_radius_km=42164.0,
                              omega=None, tau_max=18.39, energy="kepler"),
               arrival=_halo("L1"), tof_days=[10.0, 35.0], segments=4, omega_in_chi=True)
    return [
        # trust box 0.0075 / 3 halvings: from the same bang-bang start 997.7910 kg in 166
        # NLP evaluations (9 s) against 997.7874 kg in 244 (23 s) with 0.005 / 6; 0.02 was
        # worse (997.7642) (docs/research-log/cr3bp-halo.md, "Through the pipeline (issue
        # 12)")
        dict(name=l1l2["name"], definition=l1l2, dynamics=CR3BP,
             search=dict(nlp_radius=0.0075, nlp_halvings=3),
             description="Paper 001 section 5.5.3, Tables 9-10: L1 -> L2 halo (A_z 8000 km), "
                         "1000 kg, 0.5 N, 3000 s, TOF 5-35 d (paper: m_f/m0 0.9974)"),
        # ~9.5 revolutions: the tangential starts are the only ones that converged at all in
        # the local bench; half the DE seeds end with no flyable row (seeds 1, 2, 5, 8 of
        # 1-8 have one), so up to 3 restarts while no candidate's route converges
        # (docs/research-log/cr3bp-halo.md#restarts-2026-12-15-second-session)
        dict(name=circ["name"], definition=circ, dynamics=CR3BP,
             search=dict(tangential_starts=[0.3, 0.5, 0.8], energy_starts=1, restarts=3),
             description="Paper 001 section 5.5.1, Tables 5-6: circular r0 125 000 km -> L1 "
                         "halo (A_z 8000 km), 1500 kg, 0.33 N, 3800 s, TOF 30-50 d "
                         "(paper: ~49 d, 1481.5 kg, 13 switches)"),
        # the rows are chi = (TOF, tau_s, tau_h, omega) with multiple-shooting energy legs
        dict(name=gto["name"], definition=gto, dynamics=CR3BP,
             # 16 x 4 rows found no row of utilisation <= 0.5 (both fuel starts failed);
             # 24 x 8 did (docs/research-log/cr3bp-halo.md). With omega in chi, seed 2's
             # first DE had no flyable row; its second restart did (910.26 kg); seeds 1
             # and 3 needed none
             search=dict(tangential_starts=[0.3, 0.5, 0.8], energy_starts=1, population=24,
                         generations=8, restarts=2),
             description="Paper 001 section 5.5.2, Tables 7-8: GTO (perigee 400 km, apogee "
                         "42 164 km) -> tangential spiral -> L1 halo (A_z 8000 km), 1000 kg, "
                         "0.5 N, 3000 s, TOF 10-35 d, tau_s 0-18.39 TU, omega in chi (paper: "
                         "omega 0.078 fixed by step 1, m_f 0.9074 m0, 77.11 d)"),
    ]
