"""Paper report, Fig. 4: x-y paths of the representative flights, and each flight's closest approach.

The closest approach of a flight is where its running minimum clearance (``clearance_m`` in
trajectory.parquet) last decreases. There the vehicle (quadrotor sphere, cable, payload sphere, as
the simulator measures clearance) is placed against the obstacles at that moment (moving ones
where they are then) with numpy geometry (``sim.obstacles.distances``), which names the grazed
obstacle and the part of the vehicle that grazes it. Recorded steps are every ``sim.record_every``
simulator steps, so the moment is that of the first recorded step after it.
"""

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.figures import AUX, PRIMARY, coincidence_note, coinciding, draw_note, plot_variants, pyplot, save_figure
from ..core.style import COLOR, FIXED, GRAZED, LABEL, MOVING_END, MOVING_T0, START, TARGET, style
from .collect import Job

SEGMENT_SAMPLES = 41  # points per cable segment (the simulator's exact search is to 1e-5 m; this only names it)


def obstacle_set(obs: pd.DataFrame):
    """The obstacles.parquet rows as an :class:`sim.obstacles.Obstacles`."""
    from ...sim.obstacles import BOX, CYLINDER, Obstacles

    z = (obs[["z_lo_m", "z_hi_m"]].to_numpy(float) if {"z_lo_m", "z_hi_m"} <= set(obs.columns)
         else np.tile([-30.0, 0.0], (len(obs), 1)))
    return Obstacles(np.array([CYLINDER if k == "cylinder" else BOX for k in obs["kind"]], dtype=np.int64),
                     obs[["cx_m", "cy_m"]].to_numpy(float), obs[["hx_m", "hy_m"]].to_numpy(float),
                     obs["r_m"].to_numpy(float), z, obs[["vx_m_s", "vy_m_s"]].to_numpy(float))


def _radii(job: Job) -> tuple[float, float]:
    veh = ((job.summary.get("config") or {}).get("vehicle") or {})
    return float(veh.get("body_radius", 0.25)), float(veh.get("payload_radius", 0.05))


def closest_approach(job: Job) -> dict | None:
    """The moment of the flight's smallest clearance and what grazes what; None if the trajectory has no
    clearance column or the clearance never fell below its cap."""
    tr, obs = job.trajectory, job.obstacles
    if "clearance_m" not in tr or obs is None or not len(obs):
        return None
    c = tr["clearance_m"].to_numpy(float)
    dec = np.flatnonzero(np.diff(c) < 0)
    if not dec.size:
        return None
    i = int(dec[-1] + 1)
    t = float(tr["t_s"].iloc[i])
    n = 0
    while f"link{n + 1}_x_m" in tr:
        n += 1
    chain = np.array([[tr[f"{w}_{a}_m"].iloc[i] for a in "xyz"] for w in ["quad", *(f"link{k + 1}" for k in range(n))]])
    body_r, pay_r = _radii(job)
    from ...sim.obstacles import distances

    o = obstacle_set(obs)
    parts = {"quadrotor": distances(o, t, chain[:1])[0] - body_r}
    if n:
        s = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)
        seg = np.concatenate([a + s[:, None] * (b - a) for a, b in zip(chain[:-1], chain[1:])])
        parts["cable"] = distances(o, t, seg).min(axis=0)
        parts["payload"] = distances(o, t, chain[-1:])[0] - pay_r
    per = np.min(np.stack(list(parts.values())), axis=0)
    k = int(np.argmin(per))
    part = min(parts, key=lambda p: parts[p][k])
    return {"row": i, "t": t, "clearance": float(c[i]), "geometric": float(per[k]), "obstacle": int(obs.iloc[k].get(
        "index", k)), "row_obstacle": k, "kind": str(obs.iloc[k]["kind"]), "moving": bool(obs.iloc[k]["moving"]),
        "part": part, "chain_xy": chain[:, :2]}


def _patch(r, t: float, pad: float = 0.0, **kw):
    from matplotlib.patches import Circle, FancyBboxPatch, Rectangle

    cx, cy = r.cx_m + r.vx_m_s * t, r.cy_m + r.vy_m_s * t
    if r.kind == "cylinder":
        return Circle((cx, cy), r.r_m + pad, **kw)
    if pad > 0:  # the box grown by ``pad`` in every direction (rounded corners: the exact offset set)
        return FancyBboxPatch((cx - r.hx_m, cy - r.hy_m), 2 * r.hx_m, 2 * r.hy_m, boxstyle=f"round,pad={pad}", **kw)
    return Rectangle((cx - r.hx_m, cy - r.hy_m), 2 * r.hx_m, 2 * r.hy_m, **kw)


def _draw_obstacles(ax, obs: pd.DataFrame, t_final: float) -> None:
    for r in obs.itertuples():
        if bool(r.moving):
            ax.add_patch(_patch(r, 0.0, alpha=0.8, lw=0.8, zorder=1, **MOVING_T0))
            ax.add_patch(_patch(r, t_final, alpha=0.6, lw=0.8, zorder=1, **MOVING_END))
            ax.annotate("", xy=(r.cx_m + r.vx_m_s * t_final, r.cy_m + r.vy_m_s * t_final), xytext=(r.cx_m, r.cy_m),
                        arrowprops=dict(arrowstyle="->", color=MOVING_END["ec"], lw=0.6), zorder=2)
        else:
            ax.add_patch(_patch(r, 0.0, lw=0.8, zorder=1, **FIXED))


def _zoom(ax, job: Job, var: str, ca: dict, margin: float, letter: str) -> None:
    obs, tr = job.obstacles, job.trajectory
    for k, r in enumerate(obs.itertuples()):  # every obstacle where it is at the moment of closest approach
        look = MOVING_END if bool(r.moving) else FIXED
        ax.add_patch(_patch(r, ca["t"], lw=0.8, zorder=1, alpha=0.7 if bool(r.moving) else 1.0, **look))
        if k == ca["row_obstacle"]:
            ax.add_patch(_patch(r, ca["t"], zorder=2, **GRAZED))
            if margin > 0:
                ax.add_patch(_patch(r, ca["t"], pad=margin, fc="none", ec=GRAZED["ec"], lw=0.9, ls="--", zorder=2))
    ax.plot(tr["quad_x_m"], tr["quad_y_m"], lw=1.4, zorder=3, markevery=max(len(tr) // 8, 1), ms=4,
            gid=PRIMARY.format(var), **style(var))
    ax.plot(tr["payload_x_m"], tr["payload_y_m"], lw=0.8, zorder=3, alpha=0.8, color=COLOR.get(var), ls=":",
            gid=AUX.format(var))
    xy = ca["chain_xy"]
    ax.plot(xy[:, 0], xy[:, 1], "-", color="k", lw=1.0, zorder=4)
    ax.plot(*xy[0], "o", color=COLOR.get(var), mec="k", ms=6, zorder=5, gid=AUX.format(var))
    ax.plot(*xy[-1], "s", color=COLOR.get(var), mec="k", ms=4, zorder=5, gid=AUX.format(var))
    half = max(2.5, 1.5 * ca["clearance"] + 1.5)
    cx, cy = xy.mean(axis=0)
    ax.set(xlim=(cx - half, cx + half), ylim=(cy - half, cy + half), xlabel="x [m]")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_title(f"({letter}) {LABEL.get(var, var)}: {ca['clearance']:.3g} m ({ca['part']}),\nobstacle "
                 f"{ca['obstacle']}, t = {ca['t']:.1f} s", fontsize=8)


def fig4(out: Path, stem: str, layout: str, reps: dict[str, Job]) -> dict:
    """(a) quadrotor and (b) payload paths over the obstacles; one zoomed panel per flight at its closest
    approach. Returns ``t_final``, ``any_moving``, ``closest`` (variant -> :func:`closest_approach`), ``margin``
    the ``legend`` labels and ``coincide`` ("quad", "payload" -> the groups of variants whose paths coincide,
    core/figures.py: the same times and positions within a relative 1e-3; each panel's note names them)."""
    plt = pyplot()
    from matplotlib.gridspec import GridSpec
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    first = next(iter(reps.values()))
    obs = first.obstacles
    any_moving = bool(obs["moving"].astype(bool).any()) if len(obs) else False
    t_final = max(float(j.trajectory["t_s"].iloc[-1]) for j in reps.values())
    start, target = first.summary.get("start"), first.summary.get("target")
    closest = {var: closest_approach(j) for var, j in reps.items()}
    zoomed = [v for v in reps if closest[v] is not None]
    cols = max(2, len(zoomed))
    fig = plt.figure(figsize=(max(10.0, 2.6 * cols), 10.5 if zoomed else 7.5))
    gs = GridSpec(2 if zoomed else 1, 2 * cols, figure=fig, height_ratios=[2.3, 1.0] if zoomed else None)
    axes = [fig.add_subplot(gs[0, :cols]), fig.add_subplot(gs[0, cols:])]
    coincide = {}
    for ax, who, title in zip(axes, ("quad", "payload"), ("(a) quadrotor position", "(b) payload position")):
        _draw_obstacles(ax, obs, t_final)
        paths = {var: (j.trajectory["t_s"].to_numpy(float),
                       j.trajectory[[f"{who}_x_m", f"{who}_y_m"]].to_numpy(float).T) for var, j in reps.items()}
        coincide[who] = together = coinciding(paths)
        # every path tapered, widest first (paths that nearly coincide too), each with its markers
        plot_variants(ax, {var: (p[1][0], p[1][1]) for var, p in paths.items()}, [list(paths)], lw=1.0, ms=5,
                      labels={var: f"{LABEL.get(var, var)} (seed {j.summary['seed']})" for var, j in reps.items()})
        for var, j in reps.items():
            ca = closest[var]
            if ca is not None:  # where the closest approach happens
                ax.plot(*j.trajectory[[f"{who}_x_m", f"{who}_y_m"]].iloc[ca["row"]], "x", color="k", ms=6, zorder=5)
        if start and target:
            ax.plot(*start[:2], zorder=4, label="start", **START)
            ax.plot(*target[:2], zorder=4, label="target", **TARGET)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set(xlabel="x [m]", ylabel="y [m]", title=title)
        ax.grid(alpha=0.3)
        draw_note(ax, coincidence_note(paths, together))
    margin = float(first.summary.get("collision_margin_m") or 0.0)
    for k, var in enumerate(zoomed):
        ax = fig.add_subplot(gs[1, 2 * k:2 * k + 2])
        _zoom(ax, reps[var], var, closest[var], margin, chr(ord("c") + k))
    handles, _ = axes[1].get_legend_handles_labels()
    handles.append(Patch(label="fixed obstacle", **FIXED))
    if any_moving:  # no legend entry for moving obstacles on a layout that has none
        handles += [Patch(label="moving, initial (t = 0)", **MOVING_T0),
                    Patch(alpha=0.6, label=f"moving, at t = {t_final:.1f} s in (a, b); at the moment in the zooms",
                          **MOVING_END)]
    if zoomed:
        handles += [Line2D([], [], ls="", marker="x", color="k", label="closest approach"),
                    Patch(label="grazed obstacle", **GRAZED)]
        if margin > 0:
            handles.append(Line2D([], [], color=GRAZED["ec"], ls="--", lw=0.9,
                                  label=f"collision margin ({margin:g} m)"))
        handles.append(Line2D([], [], color="k", marker="o", ms=5, label="quadrotor, cable, payload (square) then"))
    fig.suptitle(f"Fig. 4: x-y plane, layout '{layout}' (median-J seed per variant)")
    fig.tight_layout(rect=(0, 0.1 if zoomed else 0.15, 1, 0.97))
    fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False, bbox_to_anchor=(0.5, 0.0), fontsize=8)
    save_figure(fig, out, stem)
    return {"t_final": t_final, "any_moving": any_moving, "closest": closest,
            "margin": margin if math.isfinite(margin) else 0.0, "legend": [h.get_label() for h in handles],
            "coincide": coincide}
