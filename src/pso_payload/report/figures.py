"""Report stage, figures 3-6 (PNG and PDF, matplotlib Agg)."""

import math
from pathlib import Path

import numpy as np
import pandas as pd

from .inputs import COLOR, LABEL, LINESTYLE, SETTLE_BAND_M, Job


# --------------------------------------------------------------------------- figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path, stem: str) -> None:
    fig.savefig(out / f"{stem}.png", dpi=120, bbox_inches="tight")
    fig.savefig(out / f"{stem}.pdf", bbox_inches="tight", metadata={"CreationDate": None})
    _plt().close(fig)


def convergence_curves(jobs: list[Job]) -> np.ndarray:
    """(seeds, iterations) gbest; shorter runs (DE stops early) are held at their last value."""
    curves = [j.convergence.sort_values("iteration")["gbest"].to_numpy(float) for j in jobs]
    k = max(len(c) for c in curves)
    return np.array([np.concatenate([c, np.full(k - len(c), c[-1])]) for c in curves])


def fig3(out: Path, stem: str, layout: str, groups: dict[str, list[Job]]) -> dict:
    """(a) gbest J, median over seeds with the IQR band (log y if it spans > 10x); (b) the same minus the best
    final J of any run on the layout, on a log axis (the variants often differ by far less than J itself)."""
    plt = _plt()
    from matplotlib.ticker import MaxNLocator

    curves = {var: convergence_curves(jobs) for var, jobs in groups.items()}
    j_star = min(float(np.nanmin(c[:, -1])) for c in curves.values())
    floor = max(abs(j_star) * 1e-7, 1e-12)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.4))
    lo_hi, finals, band = [], {}, False
    for var, c in curves.items():
        it = np.arange(c.shape[1])
        med = np.nanmedian(c, axis=0)
        finals[var] = float(med[-1])
        style = dict(color=COLOR.get(var), ls=LINESTYLE.get(var, "-"))
        ax.plot(it, med, label=f"{LABEL.get(var, var)} (n = {c.shape[0]})", **style)
        bx.plot(it, np.maximum(med - j_star, floor), **style)
        lo_hi += [med.min(), med.max()]
        if c.shape[0] > 1:
            q1, q3 = np.nanpercentile(c, [25, 75], axis=0)
            ax.fill_between(it, q1, q3, color=COLOR.get(var), alpha=0.2, lw=0)
            bx.fill_between(it, np.maximum(q1 - j_star, floor), np.maximum(q3 - j_star, floor), color=COLOR.get(var),
                            alpha=0.2, lw=0)
            lo_hi += [q1.min(), q3.max()]
            band = True
    log = bool(min(lo_hi) > 0 and max(lo_hi) / min(lo_hi) > 10)
    if log:
        ax.set_yscale("log")
    bx.set_yscale("log")
    ax.set(ylabel="global-best fitness J", title="(a) global-best J" + (" (median, IQR band)" if band else ""))
    bx.set(ylabel=f"J - J*  (J* = {j_star:.1f})", title="(b) excess over the best final J of any run (log)")
    for a in (ax, bx):
        a.set_xlabel("iteration (0 = initial swarm)")
        a.xaxis.set_major_locator(MaxNLocator(integer=True))
        a.grid(alpha=0.3)
    ax.legend()
    fig.suptitle(f"Fig. 3: fitness convergence, layout '{layout}'")
    fig.tight_layout()
    _save(fig, out, stem)
    return {"log": log, "final_median": finals, "j_star": j_star}


def _draw_obstacles(ax, obs: pd.DataFrame, t_final: float) -> None:
    from matplotlib.patches import Circle, Rectangle

    def patch(r, dx, dy, **kw):
        cx, cy = r.cx_m + dx, r.cy_m + dy
        if r.kind == "cylinder":
            return Circle((cx, cy), r.r_m, **kw)
        return Rectangle((cx - r.hx_m, cy - r.hy_m), 2 * r.hx_m, 2 * r.hy_m, **kw)

    for r in obs.itertuples():
        if bool(r.moving):
            ax.add_patch(patch(r, 0, 0, fc="#f7a8d0", ec="#d0508f", alpha=0.8, lw=0.8, zorder=1))
            ax.add_patch(patch(r, r.vx_m_s * t_final, r.vy_m_s * t_final, fc="#8e44ad", ec="#5b2c6f", alpha=0.6,
                               lw=0.8, zorder=1))
            ax.annotate("", xy=(r.cx_m + r.vx_m_s * t_final, r.cy_m + r.vy_m_s * t_final), xytext=(r.cx_m, r.cy_m),
                        arrowprops=dict(arrowstyle="->", color="#5b2c6f", lw=0.6), zorder=2)
        else:
            ax.add_patch(patch(r, 0, 0, fc="0.7", ec="0.4", lw=0.8, zorder=1))


def fig4(out: Path, stem: str, layout: str, reps: dict[str, Job]) -> dict:
    plt = _plt()
    from matplotlib.patches import Patch

    first = next(iter(reps.values()))
    obs = first.obstacles
    t_final = max(float(j.trajectory["t_s"].iloc[-1]) for j in reps.values())
    start, target = first.summary.get("start"), first.summary.get("target")
    fig, axes = plt.subplots(1, 2, figsize=(10, 7))
    for ax, who, title in zip(axes, ("quad", "payload"), ("(a) quadrotor position", "(b) payload position")):
        _draw_obstacles(ax, obs, t_final)
        for k, (var, j) in enumerate(reps.items()):  # widest first, so overlapping paths stay visible
            tr = j.trajectory
            ax.plot(tr[f"{who}_x_m"], tr[f"{who}_y_m"], color=COLOR.get(var), lw=max(4.0 - 0.9 * k, 1.0), zorder=3,
                    ls=LINESTYLE.get(var, "-"), label=f"{LABEL.get(var, var)} (seed {j.summary['seed']})")
        if start and target:
            ax.plot(*start[:2], "ks", ms=7, zorder=4, label="start")
            ax.plot(*target[:2], "r*", ms=13, zorder=4, label="target")
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set(xlabel="x [m]", ylabel="y [m]", title=title)
        ax.grid(alpha=0.3)
    handles, _ = axes[1].get_legend_handles_labels()
    handles += [Patch(fc="0.7", ec="0.4", label="fixed obstacle"),
                Patch(fc="#f7a8d0", ec="#d0508f", label="moving, initial (t = 0)"),
                Patch(fc="#8e44ad", ec="#5b2c6f", alpha=0.6, label=f"moving, final (t = {t_final:.1f} s)")]
    fig.suptitle(f"Fig. 4: x-y plane, layout '{layout}' (median-J seed per variant)")
    fig.tight_layout(rect=(0, 0.15, 1, 0.97))
    fig.legend(handles=handles, loc="lower center", ncol=3, frameon=False, bbox_to_anchor=(0.5, 0.0))
    _save(fig, out, stem)
    return {"t_final": t_final}


def fig_errors(out: Path, stem: str, layout: str, reps: dict[str, Job], who: str, title: str) -> dict:
    """Figs 5 and 6: error components against time; returns per-variant per-axis settling times."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    settle = {}
    for var, j in reps.items():
        tr = j.trajectory
        t = tr["t_s"].to_numpy()
        settle[var] = {}
        for ax, a in zip(axes, "xyz"):
            e = tr[f"{who}_err_{a}_m"].to_numpy()
            ax.plot(t, e, color=COLOR.get(var), ls=LINESTYLE.get(var, "-"),
                    label=f"{LABEL.get(var, var)} (seed {j.summary['seed']})")
            outside = np.flatnonzero(np.abs(e) > SETTLE_BAND_M)
            if not outside.size:
                settle[var][a] = 0.0
            else:  # never settled if still outside at the end
                settle[var][a] = math.nan if outside[-1] == len(t) - 1 else float(t[outside[-1] + 1])
    for ax, a in zip(axes, "xyz"):
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel(f"e_{a} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}, layout '{layout}' (median-J seed per variant)")
    fig.tight_layout()
    _save(fig, out, stem)
    return settle


