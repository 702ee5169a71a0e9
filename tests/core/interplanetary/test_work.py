"""A GTOC3 candidate whose NLP has no converged point (measured: the default
`orbit-opt request paper001-gtoc3` ended as "invalid_request - evaluator rejected the problem:
refinement failed: no converged point in the NLP" after 366 s) fails as a candidate with its
reason; the request is not reported as invalid."""
import numpy as np

from orbit_opt import catalogue
from orbit_opt.interplanetary import multileg
from orbit_opt.interplanetary import work as p001_work


def test_a_candidate_without_a_converged_nlp_point_fails_with_its_reason(monkeypatch):
    def no_point(*a, **k):
        raise multileg.NoConvergedPoint("no converged point in the NLP")
    monkeypatch.setattr(multileg, "optimise", no_point)
    p = catalogue.builtin("paper001-gtoc3")
    chi = np.zeros(len(multileg.chi_names(p.interplanetary)))
    out = p001_work.chain_route_job(p, chi, lambda *a, **k: None)
    assert out.record is None
    assert "did not converge" in out.note and "no converged point" in out.note
    assert list(out.chi) == list(chi)
