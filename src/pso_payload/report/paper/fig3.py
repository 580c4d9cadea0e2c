"""Paper report, Fig. 3: fitness convergence per layout, every run drawn, and the success rate against iteration."""

from pathlib import Path

import numpy as np

from ..core import best_known as ref
from ..core.figures import AUX, coincidence_note, coinciding, draw_note, plot_variants, pyplot, save_figure
from ..core.style import COLOR, LABEL
from .collect import Job
from .fig_errors import convergence_curves

J_UNIT = "m s^2"  # J = int t |e| dt: s x m x s


def fig3(out: Path, stem: str, layout: str, groups: dict[str, list[Job]], j_star: float | None = None,
         tolerance: float = ref.TOLERANCE) -> dict:
    """(a) global-best J per run (thin) and the median over seeds (thick; log y if it spans > 10x); (b) the same
    minus J* on a log axis; (c) the share of runs whose global best is within ``tolerance`` of J*, per iteration.

    ``j_star``: the layout's best known J (default: the best final global best of any run here). Returns the
    numbers the text needs: ``log``, ``final_median``, ``j_star``, ``success`` (final share per variant),
    ``first_success`` (first iteration with a share > 0, None if never), ``coincide`` (panel -> the groups of
    variants whose curves coincide, core/figures.py; each panel's note names them)."""
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator, PercentFormatter

    curves = {var: convergence_curves(jobs) for var, jobs in groups.items()}
    best_run = min(float(np.nanmin(c[:, -1])) for c in curves.values())
    j_star = best_run if j_star is None else min(float(j_star), best_run)
    floor = max(abs(j_star) * 1e-7, 1e-12)
    lo, hi = min(float(np.nanmin(c)) for c in curves.values()), max(float(np.nanmax(c)) for c in curves.values())
    log = bool(lo > 0 and hi / lo > 10)
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(17, 4.8))
    med, excess, share, first = {}, {}, {}, {}
    for var, c in curves.items():
        it = np.arange(c.shape[1])
        for run in c:  # every run, thin and behind the median: a multimodal layout shows its basins
            ax.plot(it, run, color=COLOR.get(var), lw=0.5, alpha=0.35, zorder=1, gid=AUX.format(var))
            bx.plot(it, np.maximum(run - j_star, floor), color=COLOR.get(var), lw=0.5, alpha=0.35, zorder=1,
                    gid=AUX.format(var))
        med[var] = (it, np.nanmedian(c, axis=0))
        excess[var] = (it, np.maximum(med[var][1] - j_star, floor))
        share[var] = (it, ref.success_curve(c, j_star, tolerance))
        hit = np.flatnonzero(share[var][1] > 0)
        first[var] = int(hit[0]) if hit.size else None
    labels = {var: f"{LABEL.get(var, var)} (n = {c.shape[0]})" for var, c in curves.items()}
    notes = []
    for a, cv, lg, val in ((ax, med, log, lambda v: f"{v:.1f}"), (bx, excess, True, lambda v: f"{v:.3g}"),
                           (cx, share, False, lambda v: f"{100 * v:.0f} %")):
        together = coinciding(cv, lg)
        plot_variants(a, cv, together, labels=labels if a is ax else None, lw=2.2 if a is not cx else 1.6)
        notes.append((a, cv, together, val))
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
    coincide = {}
    for (a, cv, together, val), panel in zip(notes, "abc"):  # after the legend: the note keeps it
        draw_note(a, coincidence_note(cv, together, val))
        coincide[panel] = together
    fig.suptitle(f"Fig. 3: fitness convergence, layout '{layout}'")
    fig.tight_layout()
    save_figure(fig, out, stem)
    return {"log": log, "final_median": {v: float(m[1][-1]) for v, m in med.items()}, "j_star": j_star,
            "success": {v: float(s[1][-1]) for v, s in share.items()}, "first_success": first, "coincide": coincide}
