"""Paper report, Figs 5-6 (per-axis errors) and the convergence curves of Fig. 3 (fig3.py); Fig. 4 in fig4.py.

Per-axis convergence (Figs 5-6) is judged on the error relative to each axis's initial error: the
time after which ``|e_a(t)|`` stays at or below ``REL_BAND`` (5 %) of ``|e_a(0)|``. An axis whose
initial error is tiny (below ``TINY_FRACTION`` = 5 % of the initial error's norm ``|e(0)|``, e.g. a
target at the start's height) would be held to a band of almost nothing; it is judged against 5 %
of ``|e(0)|`` instead and named in the text. (An absolute band, e.g. 0.25 m, is crossed first by the
axis with the smallest initial error, whatever the flight does.)"""

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.figures import AUX, coincidence_note, coinciding, draw_note, plot_variants, pyplot, save_figure
from ..core.style import COLOR, LABEL, LINESTYLE
from .collect import Job

REL_BAND = 0.05  # converged: |e_a| stays <= 5 % of |e_a(0)|
TINY_FRACTION = 0.05  # an axis with |e_a(0)| < 5 % of |e(0)| is judged against 5 % of |e(0)|


def convergence_curves(jobs: list[Job]) -> np.ndarray:
    """(seeds, iterations) gbest; shorter runs (DE stops early) are held at their last value."""
    curves = [j.convergence.sort_values("iteration")["gbest"].to_numpy(float) for j in jobs]
    k = max(len(c) for c in curves)
    return np.array([np.concatenate([c, np.full(k - len(c), c[-1])]) for c in curves])


def axis_bands(e0) -> tuple[dict[str, float], list[str]]:
    """Per-axis convergence bands from the initial error ``e0`` (3,): REL_BAND x |e_a(0)|, or REL_BAND x |e(0)|
    for an axis whose initial error is tiny; returns (bands, tiny axes)."""
    e0 = np.abs(np.asarray(e0, dtype=np.float64))
    norm = float(np.linalg.norm(e0))
    bands, tiny = {}, []
    for a, v in zip("xyz", e0):
        if v < TINY_FRACTION * norm or norm == 0.0:
            bands[a] = REL_BAND * norm
            tiny.append(a)
        else:
            bands[a] = REL_BAND * float(v)
    return bands, tiny


def time_within(t, e, band: float) -> float:
    """Time after which ``|e|`` stays <= ``band``: 0 if it never exceeds it, NaN if it still does at the end."""
    t = np.asarray(t, dtype=np.float64)
    outside = np.flatnonzero(np.abs(np.asarray(e, dtype=np.float64)) > band)
    if not outside.size:
        return 0.0
    return math.nan if outside[-1] == len(t) - 1 else float(t[outside[-1] + 1])


def axis_convergence(tr: pd.DataFrame, who: str) -> dict:
    """{"x", "y", "z": convergence time [s], "band": {axis: band [m]}, "tiny": [axes]} of one trajectory."""
    t = tr["t_s"].to_numpy()
    e = {a: tr[f"{who}_err_{a}_m"].to_numpy() for a in "xyz"}
    bands, tiny = axis_bands([e[a][0] for a in "xyz"])
    return {**{a: time_within(t, e[a], bands[a]) for a in "xyz"}, "band": bands, "tiny": tiny}


def fig_errors(out: Path, stem: str, layout: str, reps: dict[str, Job], who: str, title: str) -> dict:
    """Figs 5 and 6: error components against time, the 5 % bands dotted, the convergence times marked; curves
    that coincide drawn apart and named in the panel (core/figures.py); returns per-variant :func:`axis_convergence`."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    conv = {var: axis_convergence(j.trajectory, who) for var, j in reps.items()}
    labels = {var: f"{LABEL.get(var, var)} (seed {j.summary['seed']})" for var, j in reps.items()}
    panels = []
    for ax, a in zip(axes, "xyz"):
        curves = {var: (j.trajectory["t_s"].to_numpy(float), j.trajectory[f"{who}_err_{a}_m"].to_numpy(float))
                  for var, j in reps.items()}
        together = coinciding(curves)
        plot_variants(ax, curves, together, labels=labels, lw=1.5, ms=4)
        panels.append((ax, curves, together))
        for var, c in conv.items():
            for sign in (1, -1):
                ax.axhline(sign * c["band"][a], color=COLOR.get(var), lw=0.6, ls=":", alpha=0.7, gid=AUX.format(var))
            if math.isfinite(c[a]):
                ax.axvline(c[a], color=COLOR.get(var), lw=0.8, ls=LINESTYLE.get(var, "-"), alpha=0.6,
                           gid=AUX.format(var))
    for ax, a in zip(axes, "xyz"):
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel(f"e_{a} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    for ax, curves, together in panels:  # after the legend: the note keeps it
        draw_note(ax, coincidence_note(curves, together, lambda v: f"{v:.3g} m"))
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}, layout '{layout}' (median-J seed per variant)\n"
                 f"dotted: ±{100 * REL_BAND:.0f} % of each axis's initial error; vertical: time it stays inside")
    fig.tight_layout()
    save_figure(fig, out, stem)
    return conv
