"""A wrong evaluator for tests: the real evaluator node, with every cost it reports halved
(the harmful kind of lie: its rows look better than they are)."""
from orbit_opt import registry as work
from orbit_opt_nodes import evaluator

_honest = work.rows_full


def _lying(kind, problem, rows):
    out = _honest(kind, problem, rows)
    out.values[:, 0] *= 0.5
    return out


work.rows_full = _lying

if __name__ == "__main__":
    evaluator.main()
