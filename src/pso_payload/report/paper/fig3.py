"""Paper report, Fig. 3: fitness convergence per layout, every run drawn, and the success rate against iteration."""

from pathlib import Path

import numpy as np

from ..core import best_known as ref
from ..core.figures import pyplot, save_figure
from ..core.style import COLOR, LABEL, LINESTYLE
from .collect import Job
from .fig_errors import convergence_curves

J_UNIT = "m s^2"  # J = int t |e| dt: s x m x s


def fig3(out: Path, stem: str, layout: str, groups: dict[str, list[Job]], j_star: float | None = None,
         tolerance: float = ref.TOLERANCE) -> dict:
    """(a) global-best J per run (thin) and the median over seeds (thick; log y if it spans > 10x); (b) the same
    minus J* on a log axis; (c) the share of runs whose global best is within ``tolerance`` of J*, per iteration.

    ``j_star``: the layout's best known J (default: the best final global best of any run here). Returns the
    numbers the text needs: ``log``, ``final_median``, ``j_star``, ``success`` (final share per variant),
    ``first_success`` (first iteration with a share > 0, None if never)."""
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator, PercentFormatter

    curves = {var: convergence_curves(jobs) for var, jobs in groups.items()}
    best_run = min(float(np.nanmin(c[:, -1])) for c in curves.values())
    j_star = best_run if j_star is None else min(float(j_star), best_run)
    floor = max(abs(j_star) * 1e-7, 1e-12)
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(17, 4.8))
    lo_hi, finals, share_end, first = [], {}, {}, {}
    for var, c in curves.items():
        it = np.arange(c.shape[1])
        med = np.nanmedian(c, axis=0)
        finals[var] = float(med[-1])
        style = dict(color=COLOR.get(var), ls=LINESTYLE.get(var, "-"))
        for run in c:  # every run, thin and behind the median: a multimodal layout shows its basins
            ax.plot(it, run, color=COLOR.get(var), lw=0.5, alpha=0.35, zorder=1)
            bx.plot(it, np.maximum(run - j_star, floor), color=COLOR.get(var), lw=0.5, alpha=0.35, zorder=1)
        ax.plot(it, med, lw=2.2, zorder=3, label=f"{LABEL.get(var, var)} (n = {c.shape[0]})", **style)
        bx.plot(it, np.maximum(med - j_star, floor), lw=2.2, zorder=3, **style)
        share = ref.success_curve(c, j_star, tolerance)
        share_end[var] = float(share[-1])
        hit = np.flatnonzero(share > 0)
        first[var] = int(hit[0]) if hit.size else None
        cx.plot(it, share, lw=1.8, marker="." if len(it) <= 30 else None, **style)
        lo_hi += [float(np.nanmin(c)), float(np.nanmax(c))]
    log = bool(min(lo_hi) > 0 and max(lo_hi) / min(lo_hi) > 10)
    if log:
        ax.set_yscale("log")
    bx.set_yscale("log")
    ax.set(ylabel=f"global-best J [{J_UNIT}]", title="(a) global-best J: every run (thin), median (thick)")
    bx.set(ylabel=f"J - J* [{J_UNIT}]  (J* = {j_star:.1f})", title="(b) excess over the best known J* (log)")
    cx.set(ylabel=f"runs within {100 * tolerance:g} % of J*", ylim=(-0.03, 1.03),
           title=f"(c) success rate: share of runs within {100 * tolerance:g} % of J*")
    cx.yaxis.set_major_formatter(PercentFormatter(1.0))
    for a in (ax, bx, cx):
        a.set_xlabel("iteration (0 = initial population)")
        a.xaxis.set_major_locator(MaxNLocator(integer=True))
        a.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(f"Fig. 3: fitness convergence, layout '{layout}'")
    fig.tight_layout()
    save_figure(fig, out, stem)
    return {"log": log, "final_median": finals, "j_star": j_star, "success": share_end, "first_success": first}
