"""Paper-style figures (PNG) from plain arrays: powered arcs red, coasts blue (paper 000)."""
from __future__ import annotations

import math
import os

import matplotlib
import numpy as np

from orbit_opt.constants import AU_KM, R_EARTH_KM

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from orbit_opt.equinoctial.elements import mee_to_cartesian  # noqa: E402
from orbit_opt.views import scene  # noqa: E402

RED, BLUE = "tab:red", "tab:blue"


def _segments(t, throttle):
    """Index ranges of constant throttle."""
    if len(t) == 0:
        return []
    cuts = [0] + [i for i in range(1, len(t)) if throttle[i] != throttle[i - 1]] + [len(t)]
    return [(a, b, throttle[a] > 0.5) for a, b in zip(cuts[:-1], cuts[1:])]


def orbit_points(mee5, du_km: float, n: int = 361) -> np.ndarray:
    return np.array([mee_to_cartesian(np.r_[mee5[:5], L])[0] * du_km
                     for L in np.linspace(0, 2 * math.pi, n)])


def trajectory_3d(path, position_km, throttle, orbits=(), title=""):
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for ln in scene.arc_polylines(position_km, throttle):   # the markers' polylines too
        seg = ln.points
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=RED if ln.powered else BLUE,
                lw=1.6 if ln.powered else 0.9)
    for label, pts in orbits:
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "k--", lw=0.7, label=label)
    u, v = np.mgrid[0:2 * np.pi:30j, 0:np.pi:15j]
    R = R_EARTH_KM
    ax.plot_wireframe(R * np.cos(u) * np.sin(v), R * np.sin(u) * np.sin(v), R * np.cos(v),
                      color="0.8", lw=0.3)
    lim = np.max(np.abs(position_km)) if len(position_km) else R
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_zlim(-lim, lim)
    ax.set_xlabel("x [km]")
    ax.set_ylabel("y [km]")
    ax.set_zlabel("z [km]")
    ax.plot([], [], color=RED, label="powered")
    ax.plot([], [], color=BLUE, label="coast")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def time_series(path, t_s, y, throttle, ylabel, title="", zero_line=False, degrees=False):
    fig, ax = plt.subplots(figsize=(7, 3.6))
    yy = np.degrees(y) if degrees else y
    for a, b, powered in _segments(t_s, throttle):
        ax.plot(t_s[a:b + 1], yy[a:b + 1], color=RED if powered else BLUE)
    if zero_line:
        ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def convergence(path, generations, best, median, title=""):
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.semilogy(generations, np.maximum(best, 1e-16), label="best J_mod")
    ax.semilogy(generations, np.maximum(median, 1e-16), label="median J_mod", alpha=0.7)
    ax.set_xlabel("evaluation round (generation, restarts concatenated)")
    ax.set_ylabel("J_mod")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def trajectory_figures(out_dir, prefix, t_s, states, position_km, switching, alpha, beta,
                       throttle, orbits=(), title=""):
    """The paper's figure set for one transfer; returns the written paths."""
    os.makedirs(out_dir, exist_ok=True)
    paths = {}
    p = os.path.join(out_dir, f"{prefix}trajectory.png")
    trajectory_3d(p, position_km, throttle, orbits, title)
    paths["trajectory"] = p
    for key, y, label, kw in [
        ("switching_function", switching, "switching function S", dict(zero_line=True)),
        ("alpha", alpha, "alpha [deg]", dict(degrees=True)),
        ("beta", beta, "beta [deg]", dict(degrees=True)),
        ("mass_ratio", states[:, 6], "mass ratio x7", {}),
    ]:
        p = os.path.join(out_dir, f"{prefix}{key}.png")
        time_series(p, t_s, y, throttle, label, title, **kw)
        paths[key] = p
    return paths


def family(path, families: dict, min_time=(), free_time=(), printed=(), title=""):
    """x7f against t_f along the min-fuel families (one line per min-time start), with the
    min-time starts, the free-time extremals and the paper's printed transfers marked.
    families: job -> (t_f s array, x7f array); min_time/free_time: (t_f s, x7f) pairs;
    printed: (label, t_f s, x7f)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for job, (tf, x7f) in sorted(families.items()):
        ax.plot(np.asarray(tf) / 1000.0, x7f, lw=1.0, label=f"family from min-time start {job}")
    if len(min_time):
        m = np.asarray(min_time, float)
        ax.plot(m[:, 0] / 1000.0, m[:, 1], "ks", ms=5, label="min-time transfers")
    if len(free_time):
        f = np.asarray(free_time, float)
        ax.plot(f[:, 0] / 1000.0, f[:, 1], "g*", ms=11, label="free-time extremals (H = 0)")
    for k, (label, tf, x7f) in enumerate(printed):
        ax.plot(tf / 1000.0, x7f, "rx", ms=8, mew=2, label="paper's printed" if k == 0 else None)
        ax.annotate(label, (tf / 1000.0, x7f), textcoords="offset points", xytext=(4, -10),
                    fontsize=7, color="tab:red")
    ax.set_xlabel("t_f [1000 s]")
    ax.set_ylabel("x7f = m_f / m0")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def heliocentric(path, r_km, throttle, nodes=(), body_orbits=(), title=""):
    """Paper 001 Figs. 4-7 style: the transfer in the ecliptic-ish x-y plane of ICRF [AU],
    thrust arcs thick red, coasts thin blue, node markers, the bodies' orbits dashed.
    nodes: (label, r_km); body_orbits: (label, (n, 3) r_km)."""
    au = AU_KM
    fig, ax = plt.subplots(figsize=(6.5, 6))
    for label, pts in body_orbits:
        p = np.asarray(pts, float) / au
        ax.plot(p[:, 0], p[:, 1], "k--", lw=0.6, label=label)
    for ln in scene.arc_polylines(r_km, throttle, au):   # the markers' polylines too
        seg = ln.points
        ax.plot(seg[:, 0], seg[:, 1], color=RED if ln.powered else BLUE,
                lw=2.4 if ln.powered else 0.9)
    for label, rk in nodes:
        q = np.asarray(rk, float) / au
        ax.plot(q[0], q[1], "ko", ms=5)
        ax.annotate(label, (q[0], q[1]), textcoords="offset points", xytext=(5, 5), fontsize=8)
    ax.plot(0, 0, "o", color="orange", ms=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x [AU] (ICRF)")
    ax.set_ylabel("y [AU] (ICRF)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    if body_orbits:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def synodic(path, r_km, throttle, scene_items: dict, title=""):
    """Paper 001 Figs. 8-10 style: the transfer in the Earth-Moon synodic frame [1000 km],
    x-y and x-z projections side by side, thrust arcs thick red, coasts thin blue, the halos
    dashed, a departure spiral red, the Moon, the Earth (if in view) and the libration points
    marked.
    scene_items: scene.cr3bp_scene's dict (curves, nodes, points, bodies), km."""
    k = 1000.0
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    lines = scene.arc_polylines(r_km, throttle, k)   # the markers' polylines too
    powered = [(label, np.asarray(pts, float) / k) for label, pts in
               scene_items.get("powered", ())]
    allp = np.vstack([np.asarray(r_km, float) / k] + [p for _, p in powered])
    for ax, (i, j, lab) in zip(axes, ((0, 1, "y"), (0, 2, "z"))):
        for label, pts in scene_items.get("curves", ()):
            p = np.asarray(pts, float) / k
            ax.plot(p[:, i], p[:, j], "--", color="0.45", lw=0.7, label=label)
        for label, p in powered:     # a spiral: many turns, so thinner than a thrust arc
            ax.plot(p[:, i], p[:, j], color=RED, lw=0.8, alpha=0.8, label=label)
        for ln in lines:
            seg = ln.points
            ax.plot(seg[:, i], seg[:, j], color=RED if ln.powered else BLUE,
                    lw=2.6 if ln.powered else 0.9)
        for label, r in scene_items.get("points", ()):
            q = np.asarray(r, float) / k
            ax.plot(q[i], q[j], "x", color="m", ms=7)
            ax.annotate(label, (q[i], q[j]), textcoords="offset points", xytext=(4, 4),
                        fontsize=8)
        for label, r in scene_items.get("nodes", ()):
            q = np.asarray(r, float) / k
            ax.plot(q[i], q[j], "ko", ms=4)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        pad = 0.15 * max(hi[i] - lo[i], hi[j] - lo[j], 1.0)
        for name, r, radius in scene_items.get("bodies", ()):
            q = np.asarray(r, float) / k
            if lo[i] - 3 * pad <= q[i] <= hi[i] + 3 * pad:
                ax.add_patch(plt.Circle((q[i], q[j]), max(radius / k, 0.6 * pad / 10),
                                        color="0.5" if name == "moon" else "tab:blue"))
                ax.annotate(name.capitalize(), (q[i], q[j]), textcoords="offset points",
                            xytext=(5, -10), fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [1000 km] (synodic, barycentric)")
        ax.set_ylabel(f"{lab} [1000 km]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def thrust_profile(path, t_days, throttle, node_times=(), title=""):
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t_days, throttle, color=RED, lw=1.2)
    for label, t in node_times:
        ax.axvline(t, color="k", ls=":", lw=0.8)
        ax.annotate(label, (t, 1.02), fontsize=7)
    ax.set_xlabel("t - t0 [d]")
    ax.set_ylabel("throttle u")
    ax.set_ylim(-0.05, 1.12)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def continuation_profiles(path, stages, title=""):
    """Paper 001 Fig. 3: the throttle of each continuation step (energy, p = 2^k, bang-bang)
    and m_f per step. stages: dicts with stage, p, m_f_kg, t_days, u."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8), gridspec_kw={"width_ratios": [2, 1]})
    shown = [s for s in stages if s.get("u")]
    cmap = plt.get_cmap("viridis")
    for k, s in enumerate(shown):
        label = s["stage"] if s.get("p") is None else f"p = {s['p']:g}"
        ax.plot(s["t_days"], s["u"], lw=0.9, color=cmap(k / max(1, len(shown) - 1)), label=label)
    ax.set_xlabel("t - t0 [d]")
    ax.set_ylabel("throttle u")
    if shown:
        ax.legend(fontsize=6, ncol=2)
    mf = [s["m_f_kg"] for s in stages]
    bx.plot(range(len(mf)), mf, "o-", ms=3)
    bx.set_xlabel("continuation step")
    bx.set_ylabel("m_f [kg]")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markers_top(path, items, unit_label="m", title=""):
    """Top view (x-y) of marker geometry in display units, as a viewer would draw it.
    items: dicts with kind ("line" | "sphere" | "points"), points (n, 3), rgba, size
    (sphere: diameter; points: diameter of each), label (a legend entry, "" for none)."""
    fig, ax = plt.subplots(figsize=(6.5, 6))
    seen = set()
    for it in items:
        pts = np.asarray(it["points"], float).reshape(-1, 3)
        label = it.get("label", "")
        label = label if label and label not in seen else None
        seen.add(label)
        color = tuple(it["rgba"])
        if it["kind"] == "line":
            ax.plot(pts[:, 0], pts[:, 1], color=color, lw=1.4, label=label)
        elif it["kind"] == "sphere":
            ax.add_patch(plt.Circle((pts[0, 0], pts[0, 1]), it["size"] / 2, color=color,
                                    label=label))
        else:
            ax.plot(pts[:, 0], pts[:, 1], "o", color=color, mec="k", mew=0.5, ms=4, label=label)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel(f"x [{unit_label}]")
    ax.set_ylabel(f"y [{unit_label}]")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    if seen - {None}:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
