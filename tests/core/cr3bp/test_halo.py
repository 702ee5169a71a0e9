"""CR3BP constants, ballistic dynamics + STM, halo orbits (paper 001 section 5).

The reference figures (periods 2.7459 / 3.4086 TU, x0, v_y0, the far-crossing z) are the
ones measured independently (docs/model-facts.md#cr3bp-constants) and printed in the paper's
Table 9; the module computes them, the tests only compare.
"""
import json
import math
import os
import pickle

import numpy as np
import pytest

from orbit_opt.cr3bp import ballistic, halo
from orbit_opt.cr3bp.earth_moon import (EARTH_MOON,
                                        EARTH_MOON_SIDEREAL,
                                        SystemConstants,
                                        earth_moon,
                                        libration_point)
from orbit_opt.cr3bp.halo import HaloOrbit, halo_orbit

MU = EARTH_MOON.mu
L_KM = EARTH_MOON.length_km


@pytest.fixture(autouse=True, scope="module")
def isolated_cache(tmp_path_factory):
    """Each test module run gets its own empty halo table (the heyoka JIT cache is shared)."""
    mp = pytest.MonkeyPatch()
    mp.setenv("ORBIT_OPT_HALO_CACHE", str(tmp_path_factory.mktemp("halos")))
    halo.clear_memory_cache()
    yield
    halo.clear_memory_cache()
    mp.undo()


# ------------------------------------------------------------------------------- constants

def test_constants_and_units():
    assert MU == pytest.approx(0.01215058560962404, abs=1e-17)
    assert EARTH_MOON.time_s == pytest.approx(375190.26, abs=0.01)
    assert EARTH_MOON_SIDEREAL.time_s == pytest.approx(375699.8, abs=0.1)
    assert EARTH_MOON.tu_to_days(EARTH_MOON.days_to_tu(13.48)) == pytest.approx(13.48)
    assert EARTH_MOON.days_to_tu(1.0) == pytest.approx(0.2302832, abs=1e-7)
    with pytest.raises(ValueError, match="time_unit"):
        earth_moon("lunar")
    with pytest.raises(ValueError, match="mu"):
        SystemConstants(mu=float("nan"), length_km=1.0, time_s=1.0)


def test_libration_points_are_equilibria():
    xs = {p: libration_point(MU, p) for p in ("L1", "L2", "L3", "L4", "L5")}
    assert xs["L1"][0] == pytest.approx(0.8369151, abs=1e-7)
    assert xs["L2"][0] == pytest.approx(1.1556822, abs=1e-7)
    # L3 < Earth < L1 < Moon < L2 on the x axis
    x = [xs["L3"][0], -MU, xs["L1"][0], 1 - MU, xs["L2"][0]]
    assert x == sorted(x)
    for p, r in xs.items():
        f = ballistic.rhs(np.r_[r, 0.0, 0.0, 0.0], MU)
        assert np.max(np.abs(f)) < 1e-13, p
    with pytest.raises(ValueError, match="libration point"):
        libration_point(MU, "L6")


# ------------------------------------------------------------------------------- ballistic

S_ARC = np.array([0.85, 0.02, 0.03, 0.01, 0.15, -0.02])   # a generic (non-periodic) state


def test_jacobi_conserved_on_ballistic_arc():
    ta = ballistic.new_integrator(MU)
    ta.state[:] = S_ARC
    ta.time = 0.0
    grid = np.linspace(0.0, 6.0, 61)
    out = ta.propagate_grid(grid)[-1]
    C = ballistic.jacobi(out.T, MU)
    assert np.ptp(C) < 1e-12
    # and it is the textbook expression
    x, y, z, vx, vy, vz = S_ARC
    r1 = math.sqrt((x + MU) ** 2 + y ** 2 + z ** 2)
    r2 = math.sqrt((x - 1 + MU) ** 2 + y ** 2 + z ** 2)
    C0 = x * x + y * y + 2 * (1 - MU) / r1 + 2 * MU / r2 - (vx * vx + vy * vy + vz * vz)
    assert C[0] == pytest.approx(C0, abs=1e-14)


def test_stm_against_finite_differences():
    t = 2.0
    sf, Phi = ballistic.propagate_stm(S_ARC, t, MU)
    assert np.allclose(sf, ballistic.propagate(S_ARC, t, MU), atol=1e-13)
    h = 1e-6
    fd = np.empty((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        fd[:, j] = (ballistic.propagate(S_ARC + e, t, MU)
                    - ballistic.propagate(S_ARC - e, t, MU)) / (2 * h)
    assert np.max(np.abs(Phi - fd)) < 1e-6 * max(1.0, np.max(np.abs(Phi)))
    # symplectic structure of the CR3BP flow: det(Phi) = 1
    assert np.linalg.det(Phi) == pytest.approx(1.0, abs=1e-9)


# ------------------------------------------------------------------------------- halos

def _check_periodic(h: HaloOrbit, A_z_km: float):
    s0 = h.x0
    # independent propagation (not the orbit's own dense output)
    sT = ballistic.propagate(s0, h.T_h, MU)
    assert np.max(np.abs(sT - s0)) < 1e-9
    assert h.periodicity_error < 1e-9
    assert abs(s0[2]) * L_KM == pytest.approx(A_z_km, abs=1e-9)
    assert s0[1] == 0.0 and s0[3] == 0.0 and s0[5] == 0.0 and s0[4] > 0
    # half period: back on the x-z plane, crossing perpendicularly
    sh = ballistic.propagate(s0, h.T_h / 2, MU)
    assert abs(sh[1]) < 1e-10 and abs(sh[3]) < 1e-10 and abs(sh[5]) < 1e-10
    return sh


@pytest.mark.parametrize("point, T_ref, x0_ref, vy0_ref, z_far_km", [
    ("L1", 2.7459, 0.823383, 0.133228, -6910.0),      # Table 9 tau_h1 bound; docs/model-facts.md#cr3bp-constants
    ("L2", 3.4086, 1.117212, 0.185219, -11209.0),     # Table 9 tau_h2 bound
])
def test_paper_halos_8000_km(point, T_ref, x0_ref, vy0_ref, z_far_km):
    h = halo_orbit(point, 8000.0)
    assert h.T_h == pytest.approx(T_ref, abs=1e-4)
    assert h.state0[0] == pytest.approx(x0_ref, abs=2e-6)
    assert h.state0[4] == pytest.approx(vy0_ref, abs=2e-6)
    sh = _check_periodic(h, 8000.0)
    assert sh[2] * L_KM == pytest.approx(z_far_km, abs=1.0)
    assert h.residual < 1e-12
    # reference crossing on the Earth side of the libration point
    assert h.state0[0] < h.libration_point[0] < sh[0]


@pytest.mark.parametrize("point", ["L1", "L2"])
@pytest.mark.parametrize("A_z_km", [5000.0, 12000.0])
def test_neighbour_amplitudes(point, A_z_km):
    h = halo_orbit(point, A_z_km)
    _check_periodic(h, A_z_km)
    T8 = halo_orbit(point, 8000.0).T_h
    assert abs(h.T_h - T8) < 0.02 and h.T_h != T8


def test_large_amplitude_needs_continuation():
    h = halo_orbit("L2", 20000.0)
    assert h.how.startswith("continuation")
    _check_periodic(h, 20000.0)
    assert h.T_h < halo_orbit("L2", 8000.0).T_h          # L2 periods fall with A_z


def test_south_is_mirror_of_north():
    n = halo_orbit("L1", 8000.0, "north")
    s = halo_orbit("L1", 8000.0, "south")
    assert s.state0[2] == -n.state0[2] and s.T_h == n.T_h
    assert np.allclose(s.state(0.7), halo.mirror(n.state(0.7)), atol=1e-13)
    _check_periodic(s, 8000.0)


def test_state_phase_convention():
    h = halo_orbit("L1", 8000.0)
    assert np.array_equal(h.state(0.0), h.x0)
    tau = 0.9
    assert np.allclose(h.state(tau), ballistic.propagate(h.x0, tau, MU), atol=1e-13)
    assert np.allclose(h.state(tau + h.T_h), h.state(tau), atol=1e-12)     # mod T_h
    assert np.allclose(h.states([0.0, tau]), np.vstack([h.x0, h.state(tau)]), atol=1e-13)
    d = 1e-6
    fd = (h.state(tau + d) - h.state(tau - d)) / (2 * d)
    assert np.allclose(h.state_rate(tau), fd, atol=1e-8)
    assert h.state(0.3)[1] > 0           # motion in +y after tau_h = 0
    assert ballistic.jacobi(h.state(2.0), MU) == pytest.approx(h.jacobi, abs=1e-12)


# ------------------------------------------------------------------------------- errors

@pytest.mark.parametrize("kwargs, field", [
    (dict(point="L3"), "point"),
    (dict(point="l1"), "point"),
    (dict(A_z_km=0.0), "A_z_km"),
    (dict(A_z_km=-8000.0), "A_z_km"),
    (dict(A_z_km=float("nan")), "A_z_km"),
    (dict(A_z_km=float("inf")), "A_z_km"),
    (dict(A_z_km="8000"), "A_z_km"),
    (dict(A_z_km=5e5), "A_z_km"),
    (dict(branch="east"), "branch"),
    (dict(constants=0.0121), "constants"),
])
def test_bad_input(kwargs, field):
    with pytest.raises(ValueError, match=field):
        halo_orbit(**kwargs)


def test_no_solution_past_the_fold():
    # The L2 family's reference-crossing z stops growing near 29 000 km: no orbit there.
    with pytest.raises(ValueError, match="A_z_km"):
        halo_orbit("L2", 40000.0)


def test_state_rejects_nan():
    with pytest.raises(ValueError, match="tau_h"):
        halo_orbit("L1", 8000.0).state(float("nan"))


# ------------------------------------------------------------------------------- caches

def test_memory_and_disk_cache():
    h1 = halo_orbit("L1", 8000.0)
    assert halo_orbit("L1", 8000.0) is h1                       # in-process hit
    path = halo.cache_path()
    with open(path) as f:
        table = json.load(f)["orbits"]
    assert any(e["point"] == "L1" and e["A_z_km"] == 8000.0 for e in table.values())
    halo.clear_memory_cache()
    h2 = halo_orbit("L1", 8000.0)                                # disk hit
    assert h2 is not h1 and h2 == h1                             # bit-identical fields
    assert h2.state0 == h1.state0 and h2.T_h == h1.T_h
    # the time unit does not change the orbit: the same entry serves the sidereal unit
    h3 = halo_orbit("L1", 8000.0, constants=EARTH_MOON_SIDEREAL)
    assert h3.state0 == h1.state0 and h3.T_h_days > h1.T_h_days


def test_corrupt_cache_entry_is_recomputed():
    h1 = halo_orbit("L2", 8000.0)
    path = halo.cache_path()
    with open(path) as f:
        d = json.load(f)
    for e in d["orbits"].values():
        if e["point"] == "L2" and e["A_z_km"] == 8000.0:
            e["state0"][4] += 1e-3                                # no longer periodic
    with open(path, "w") as f:
        json.dump(d, f)
    halo.clear_memory_cache()
    h2 = halo_orbit("L2", 8000.0)
    assert h2.state0 == h1.state0
    with open(path, "w") as f:
        f.write("{ not json")
    halo.clear_memory_cache()
    assert halo_orbit("L2", 8000.0).state0 == h1.state0
    assert os.path.exists(path)


def test_pickle_roundtrip():
    h = halo_orbit("L1", 8000.0)
    h2 = pickle.loads(pickle.dumps(h))
    assert h2 == h and np.array_equal(h2.state(1.0), h.state(1.0))
