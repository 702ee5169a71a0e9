"""The CR3BP global stage ranks rows by flyability (strategies/cr3bp_work.py): a row is flyable
when the route's first step, the fuel start at p = 1 (bounded thrust), converges from its
energy solution. At the paper's L1 -> L2 chi there are several energy extremals; the 996 kg
one is flyable, the ~966 kg one (utilisation 1.7) is not."""
import numpy as np
import pytest

from orbit_opt import catalogue
from orbit_opt.cr3bp.leg import CR3BPRouteOptions
from orbit_opt.cr3bp import work as cw

PAPER_CHI = np.array([3.104, 0.3451, 1.4874])     # 13.48 d, Table 10's solution


def test_row_costs_rank_every_flyable_row_first():
    p = catalogue.builtin("paper001-l1halo-l2halo")
    out = np.full((4, cw.ENERGY_OUT), np.nan)
    # energy m_f [kg], converged, ..., utilisation, flyable, m_f at p = 1 [kg]
    out[:, 0] = [996.0, 999.0, 971.0, np.nan]
    out[:, 1] = [1.0, 1.0, 1.0, 0.0]
    out[:, 2 + cw.WARM] = [0.2, 0.1, 1.2, np.nan]
    out[:, 3 + cw.WARM] = [1.0, 0.0, 1.0, np.nan]
    out[:, 4 + cw.WARM] = [995.5, np.nan, 988.0, np.nan]
    c = cw.row_costs(p, out)
    assert c[0] == -995.5 and c[2] == -988.0          # flyable: -m_f at p = 1
    assert -1.0 < c[1] < 0.0                           # higher energy m_f, but not flyable
    assert c[3] == 1.0                                 # no energy solution
    assert list(np.argsort(c)) == [0, 2, 1, 3]


@pytest.fixture(scope="module")
def branches():
    p = catalogue.builtin("paper001-l1halo-l2halo").with_overrides(["search.energy_starts=0"])
    tp, leg = cw.SOLVERS.get(p)
    x0, xf, tof = tp.boundary(PAPER_CHI)
    sols = leg.energy_solutions(x0, xf, tof, CR3BPRouteOptions(energy_starts=24), tp.act_origin, seed=3)
    hi = [s for s in sols if s[0] * 1000 > 990.0]
    lo = [s for s in sols if s[0] * 1000 < 975.0]
    assert hi and lo, [s[0] for s in sols]
    return p, hi[0], lo[0]


def test_energy_rows_flag_the_flyable_branch(branches):
    p, hi, lo = branches
    rows = np.array([np.r_[PAPER_CHI, z[1], np.zeros(cw.WARM)] for z in (hi, lo)])
    out = cw.energy_rows(p, rows)
    assert np.array_equal(out[:, 1], [1.0, 1.0])
    assert out[0, 0] == pytest.approx(hi[0] * 1000, abs=1e-6)
    assert out[1, 0] == pytest.approx(lo[0] * 1000, abs=1e-6)
    assert out[0, 2 + cw.WARM] < 0.5 < out[1, 2 + cw.WARM]     # utilisation
    assert out[0, 3 + cw.WARM] == 1.0 and out[1, 3 + cw.WARM] == 0.0
    # the flyable row's m_f at p = 1: bounded thrust burns more than the energy law here
    assert 990.0 < out[0, 4 + cw.WARM] < out[0, 0] and np.isnan(out[1, 4 + cw.WARM])
    # and the flag is what the route job meets: its fuel start fails from the other branch
    res = cw.route_job(p, np.r_[PAPER_CHI, lo[1]], lambda *a, **k: None)
    assert res.record is None and "fuel start at p = 1" in res.note
