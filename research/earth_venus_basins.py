"""Earth-Venus: the NLP over chi from the best basins of research/earth_venus_scan.py's grid.

  python research/earth_venus_basins.py SCAN_LOG [--top 4] [--maxiter 30] [--processes 2]
                                        [--save]

A basin's start is a grid point whose bang-bang m_f is at least its grid neighbours' (in t0 and
in the TOF fraction). From the `top` best starts, multileg.optimise (SLSQP, costate gradients)
runs to a local optimum. --save stores the best optimum as solutions/paper001-earth-venus.json
when it beats the stored one. Last line: JSON.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np


def _basins(scan: dict, top: int) -> list[dict]:
    n_t0 = len(scan["t0_mjd2000"])
    # the scan's order: every t0 for the first fraction, then the next fraction
    cells = {(k % n_t0, k // n_t0): r for k, r in enumerate(scan["grid"])}

    def m(c):
        r = cells.get(c)
        return -np.inf if r is None or r["m_f_kg"] is None or r.get("law") != "bang_bang" \
            else r["m_f_kg"]

    peaks = []
    for (i, j), r in cells.items():
        if m((i, j)) == -np.inf:
            continue
        if all(m((i, j)) >= m((i + di, j + dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1)
               if (di, dj) != (0, 0)):
            peaks.append(r)
    return sorted(peaks, key=lambda r: -r["m_f_kg"])[:top]


def _optimise(args):
    chi0, maxiter = args
    from orbit_opt.interplanetary import cases as catalogue, multileg
    pb = catalogue.by_name("earth-venus")
    t = time.perf_counter()
    res = multileg.optimise(pb, np.array(chi0, float), maxiter=maxiter)
    s = res.solution
    return dict(start=chi0, chi=res.chi.tolist(), m_f_kg=float(res.m_f_kg), law=s.law,
                converged=bool(s.converged), switches=len(s.switch_times_s),
                residual=float(s.residual_norm), active_bounds=res.active_bounds,
                gradient=res.gradient.tolist(), message=str(res.message),
                tof_days=float(sum(res.chi[1:])), wall_s=round(time.perf_counter() - t, 1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scan_log")
    ap.add_argument("--top", type=int, default=4)
    ap.add_argument("--maxiter", type=int, default=30)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--save", action="store_true")
    args = ap.parse_args()
    with open(args.scan_log) as fh:
        scan = json.loads(fh.read().strip().splitlines()[-1])
    starts = _basins(scan, args.top)
    for s in starts:
        print("start", json.dumps({k: s[k] for k in ("chi", "m_f_kg", "switches")}), flush=True)
    with mp.get_context("fork").Pool(args.processes) as pool:
        results = []
        for r in pool.imap(_optimise, [(s["chi"], args.maxiter) for s in starts]):
            results.append(r)
            print(json.dumps(r), flush=True)
    ok = [r for r in results if r["converged"] and r["law"] == "bang_bang"]
    best = max(ok, key=lambda r: r["m_f_kg"]) if ok else None
    out = {"starts": len(starts), "results": results, "best": best}
    if args.save and best is not None:
        from orbit_opt.interplanetary import cases as catalogue, multileg
        from orbit_opt.interplanetary import store as solution_io
        pb = catalogue.by_name("earth-venus")
        stored = solution_io.load(pb.name)["m_f_kg"]
        if best["m_f_kg"] > stored + 1e-6:
            chi = np.array(best["chi"], float)
            sol = multileg.solve_at(pb, chi)
            names = multileg.chi_names(pb)
            rec = multileg.solution_record(pb, chi, sol, extra={
                "gradient_kg_per_chi_unit": dict(zip(names, best["gradient"])),
                "active_bounds": best["active_bounds"],
                "note": "NLP (SLSQP, costate gradients) from the best basins of a grid over "
                        "Table 2's whole box (research/earth_venus_scan.py, "
                        "research/earth_venus_basins.py)"})
            out["saved"] = solution_io.save(rec)
            out["stored_before_kg"] = stored
    print(json.dumps(out))


if __name__ == "__main__":
    main()
