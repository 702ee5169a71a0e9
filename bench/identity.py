"""Bit-identity of the numbers across a change that should not move them (a refactor).

Prints, per item, a SHA-256 of every float it produces (as float.hex) plus a headline figure:
  stored/<file>       each stored solution re-propagated by the heyoka propagators
                      (paper 000: J_mod evaluation; two-body chains: the resumed exact bang-bang
                      Newton check; CR3BP: the leg propagated from its stored x0, lambda0)
  pipeline/<dynamics> one short request of each dynamics through the strategy (LocalPipeline)
  batch/mee           200 random rows through the scalar and SIMD evaluators (bench/evaluator_batch)

    python bench/identity.py [--skip-pipeline] [--deep] [--out FILE] [--compare FILE]

  --deep              three longer requests: L1 -> L2 with 6 NLP rounds, Earth-Mars with a
                      12-iteration NLP, paper 000 by method=continuation (about 4 min)

It runs against either layout (the imports fall back to the one before the house move), so
`PYTHONPATH=<old tree>/src/orbit_opt_nodes python bench/identity.py --out before.json` in a
checkout of the old commit, then `--compare before.json` here, checks a refactor end to end.

The last line is one JSON object {item: {"sha": ..., "headline": ...}}; with --compare the
items that differ from FILE's are listed and the exit status is 1 if any does.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np

from orbit_opt import catalogue, solutions
from orbit_opt.strategies import solve_local

try:        # the layout since the house move
    from orbit_opt.cr3bp.definition import from_definition
    from orbit_opt.cr3bp.leg import LegSolver
    from orbit_opt.equinoctial import store as equinoctial_store
    from orbit_opt.equinoctial.cost import TransferEvaluator
    from orbit_opt.interplanetary import multileg, resume
    from orbit_opt.interplanetary import store as solution_io
    from orbit_opt.interplanetary.cases import by_name
    from orbit_opt.verify.interplanetary import check_record
except ImportError:   # the layout before it (1031a0b): this script compares the two trees
    from orbit_opt import solutions as equinoctial_store
    from orbit_opt.cost import TransferEvaluator
    from orbit_opt.cr3bp.leg import LegSolver
    from orbit_opt.cr3bp.problems import from_definition
    from orbit_opt.interplanetary import multileg, resume, solution_io
    from orbit_opt.interplanetary.catalogue import by_name
    from orbit_opt.interplanetary.check import check_record


def _floats(obj, out):
    """Every float (and int) of a nested structure, in a fixed order."""
    if isinstance(obj, dict):
        for k in sorted(obj):
            _floats(obj[k], out)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            _floats(v, out)
    elif isinstance(obj, np.ndarray):
        _floats(obj.tolist(), out)
    elif isinstance(obj, (bool, np.bool_)):
        out.append(str(bool(obj)))
    elif isinstance(obj, (int, np.integer)):
        out.append(str(int(obj)))
    elif isinstance(obj, (float, np.floating)):
        out.append(float(obj).hex())
    elif isinstance(obj, str):
        out.append(obj)
    return out


def _sha(obj) -> str:
    return hashlib.sha256("|".join(_floats(obj, [])).encode()).hexdigest()[:16]


def _evaluation(e) -> dict:
    return {"x7f": e.x7f, "tf_s": e.tf_s, "j_mod": e.j_mod, "residuals": e.residuals,
            "arcs": [list(a) for a in e.arcs], "status": int(e.status)}


def stored_items() -> dict:
    out = {}
    for rec in solutions.load_all():
        f, dyn = rec["_file"], rec.get("dynamics", "mee_indirect")
        if dyn == "mee_indirect":
            p = catalogue.builtin(rec["problem"])
            e = TransferEvaluator(p, tol=rec["integration_tolerance"]).evaluate(
                equinoctial_store.chi_of(rec))
            d = _evaluation(e)
            out[f"stored/{f}"] = {"sha": _sha(d), "headline": f"x7f {e.x7f:.12f}"}
        elif dyn == "cr3bp":
            sol = rec
            tp = from_definition(catalogue.builtin(f[:-len(".json")]).definition)
            leg = LegSolver(tp.spacecraft, tp.constants)
            lg = sol["legs"][0]
            pr = leg.propagate(lg["x0"], lg["lambda0"], lg["t1"] - lg["t0"], lg["law"])
            d = {"y": pr.y, "switches": list(getattr(pr, "switches", []) or [])}
            out[f"stored/{f}"] = {"sha": _sha(d),
                                  "headline": f"m {pr.y[6]:.12f}"}
        else:
            name = rec["problem"]
            pb = by_name(name)
            r = solution_io.load(name)
            if "chi" not in r:        # a single-leg record: the independent check only
                why = check_record(r)
                out[f"stored/{f}"] = {"sha": _sha([why, r["legs"]]),
                                      "headline": f"check {why or 'ok'}"}
                continue
            chi, sol = resume.solution(pb, r, multileg.segment_counts(pb))
            d = {"chi": chi, "m_f": sol.m_f_kg, "switch": sol.switch_times_s,
                 "res": sol.residual_norm}
            out[f"stored/{f}"] = {"sha": _sha(d), "headline": f"m_f {sol.m_f_kg:.9f}"}
    return out


# One short request per dynamics (the tests' own short settings)
PIPELINE = {
    "mee": ("paper000-global", ["method=ihm", "de.population=16", "de.max_generations=4",
                                "de.seed=7", "refinement.candidates=1"]),
    "two_body": ("paper001-earth-mars", ["search.population=8", "search.generations=2",
                                         "search.candidates=1", "search.nlp_iterations=3"]),
    "cr3bp": ("paper001-l1halo-l2halo", ["definition.tof_days=[12.0, 15.0]",
                                         "definition.tau_h1_bounds=[0.2, 0.5]",
                                         "definition.tau_h2_bounds=[1.3, 1.7]",
                                         "search.population=8", "search.generations=2",
                                         "search.energy_starts=4", "search.nlp_rounds=1",
                                         "search.nlp_iterations=5", "search.candidates=2",
                                         "search.seed=2"]),
}


DEEP = {
    "cr3bp_rounds": ("paper001-l1halo-l2halo", ["definition.tof_days=[12.0, 15.0]",
                                                "definition.tau_h1_bounds=[0.2, 0.5]",
                                                "definition.tau_h2_bounds=[1.3, 1.7]",
                                                "search.population=8", "search.generations=2",
                                                "search.energy_starts=4", "search.nlp_rounds=6",
                                                "search.nlp_iterations=15",
                                                "search.candidates=2", "search.seed=3"]),
    "two_body_nlp": ("paper001-earth-mars", ["search.population=8", "search.generations=3",
                                             "search.candidates=2", "search.nlp_iterations=12"]),
    "mee_continuation": ("paper000-global", ["method=continuation",
                                             "continuation.multistart_samples=100",
                                             "continuation.multistart_solves=6",
                                             "continuation.starts=1"]),
}


def pipeline_items(cases=PIPELINE, prefix="pipeline") -> dict:
    out = {}
    for dyn, (name, sets) in cases.items():
        o = solve_local(catalogue.builtin(name).with_overrides(sets))
        body = {"status": o.status, "chi": o.chi, "record": o.record,
                "evaluation": _evaluation(o.evaluation) if o.evaluation is not None
                and hasattr(o.evaluation, "x7f") else None}
        if o.record is not None:
            # "derived" (the bounds a definition left out, #23) is new metadata, not a result
            body["record"] = {k: v for k, v in o.record.items()
                              if k not in ("pipeline", "derived")}
        head = (f"{o.status} m_f {o.record['m_f_kg']:.9f}" if o.record else
                f"{o.status} x7f {o.evaluation.x7f:.12f}" if o.evaluation is not None
                else o.status)
        out[f"{prefix}/{dyn}"] = {"sha": _sha(body), "headline": head}
    return out


def batch_items() -> dict:
    p = catalogue.builtin("paper000-global")
    ev = TransferEvaluator(p)
    rng = np.random.default_rng(11)
    lo, hi = np.asarray(p.lower, float), np.asarray(p.upper, float)
    rows = lo + rng.random((200, len(lo))) * (hi - lo)
    scalar = [ev.evaluate(r).j_mod for r in rows]
    batch = list(ev.batch(rows))
    return {"batch/mee": {"sha": _sha([scalar, batch]),
                          "headline": f"sum J_mod {float(np.sum(scalar)):.9e}"}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--skip-pipeline", action="store_true")
    ap.add_argument("--deep", action="store_true")
    ap.add_argument("--out")
    ap.add_argument("--compare")
    a = ap.parse_args(argv)
    items = {}
    items.update(stored_items())
    items.update(batch_items())
    if not a.skip_pipeline:
        items.update(pipeline_items())
    if a.deep:
        items.update(pipeline_items(DEEP, "deep"))
    for k, v in items.items():
        print(f"{k:48s} {v['sha']}  {v['headline']}", file=sys.stderr)
    status = 0
    if a.compare:
        with open(a.compare) as fh:
            before = json.loads(fh.read().strip().splitlines()[-1])
        diff = [k for k in items if k in before and before[k]["sha"] != items[k]["sha"]]
        missing = [k for k in before if k not in items]
        items["_compare"] = {"same": sorted(set(items) & set(before) - set(diff)),
                             "different": diff, "missing": missing}
        status = 1 if diff or missing else 0
    line = json.dumps(items)
    if a.out:
        with open(a.out, "w") as fh:
            fh.write(line + "\n")
    print(line)
    return status


if __name__ == "__main__":
    sys.exit(main())
