"""Figures of every report: matplotlib without a display, saved as PNG and PDF (no creation date, so a rebuilt
figure is the same byte for byte); the variants' curves in their styles (core/style.py), drawn so that curves
that coincide stay visible, and the note in the panel that says which coincide (docs/model.md, "Figures").

Curves coincide when they share their x values and their largest relative difference (:func:`rel_diff`) is below
``COINCIDE`` = 1e-3 over the whole curve. Each variant has its own marker; on a long curve the markers sit at
``MARKS`` staggered positions (no two variants share one), and in a group that coincides the first curve is drawn
widest with the largest markers, the next ones narrower on top, so every colour shows."""

import math
import textwrap
from pathlib import Path

import numpy as np

from .style import label, style

COINCIDE = 1e-3  # largest relative difference below which two curves coincide
MARKS = 8  # markers per curve on a curve of more than 2 x MARKS points (every point on a shorter one)
PRIMARY = "variant={}"  # gid of a variant's own curve: its colour, line style and marker
AUX = "variant-aux={}"  # gid of a variant's other marks (per-run lines, bands, intervals): its colour
NOTE = "coincidence-note"  # gid of the note that says which curves coincide


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, out: Path, stem: str) -> None:
    fig.savefig(out / f"{stem}.png", dpi=120, bbox_inches="tight")
    fig.savefig(out / f"{stem}.pdf", bbox_inches="tight", metadata={"CreationDate": None})
    pyplot().close(fig)


def rel_diff(a, b, log: bool = False) -> float:
    """Largest relative difference of two curves over the same x: on a log axis point by point,
    |a_i - b_i| / max(|a_i|, |b_i|); on a linear axis against the curves' scale, max |a_i - b_i| / max(|a|, |b|)
    (what the eye sees there). 0 for equal values (both 0, NaN or inf); inf if the shapes or the NaNs differ."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or (np.isnan(a) != np.isnan(b)).any():
        return math.inf
    keep = ~np.isnan(a)
    a, b = a[keep], b[keep]
    if not a.size:
        return 0.0
    same = a == b
    with np.errstate(invalid="ignore"):
        d = np.abs(np.where(same, 0.0, a - b))
    if not np.isfinite(d).all():
        return math.inf
    if log:
        den = np.maximum(np.abs(a), np.abs(b))
        return float(np.max(np.divide(d, den, out=np.zeros_like(d), where=~same)))
    scale = max(float(np.max(np.abs(v[np.isfinite(v)]), initial=0.0)) for v in (a, b))
    return float(d.max() / scale) if scale > 0 else 0.0


def coinciding(curves: dict, log: bool = False, rtol: float = COINCIDE) -> list[list[str]]:
    """Groups of two or more variants whose curves ``{variant: (x, y)}`` coincide: the same x, and y within
    ``rtol`` (:func:`rel_diff`) of the group's first curve; groups and members in the order of ``curves``."""
    groups: list[list[str]] = []
    for var, (x, y) in curves.items():
        for g in groups:
            x0, y0 = curves[g[0]]
            if np.shape(x) == np.shape(x0) and np.array_equal(x, x0) and rel_diff(y, y0, log) < rtol:
                g.append(var)
                break
        else:
            groups.append([var])
    return [g for g in groups if len(g) > 1]


def _names(vs) -> str:
    vs = [label(v) for v in vs]
    return vs[0] if len(vs) == 1 else ", ".join(vs[:-1]) + " and " + vs[-1]


def coincidence_note(curves: dict, groups: list[list[str]], value=lambda v: f"{v:.4g}", rtol: float = COINCIDE,
                     width: int = 60) -> str | None:
    """The panel's note on the ``groups`` of :func:`coinciding` (None if there is none): the curves that coincide,
    named; a group on one value says so ("every variant but DE (baseline) stays at 0 %", ``value`` formats it)."""
    parts = []
    for g in groups:
        y = np.asarray(curves[g[0]][1], dtype=np.float64)
        fin = y[np.isfinite(y)]
        flat = fin.size == y.size and fin.size > 0 and np.ptp(fin) <= rtol * max(float(np.max(np.abs(fin))), 0.0)
        rest = [v for v in curves if v not in g]
        if flat and not rest:
            parts.append(f"every variant stays at {value(fin[0])}: {_names(g)}")
        elif flat and len(rest) == 1:
            parts.append(f"every variant but {label(rest[0])} stays at {value(fin[0])}: {_names(g)}")
        elif flat:
            parts.append(f"{_names(g)} stay at {value(fin[0])}")
        else:
            parts.append(("every variant: " if not rest else "") + _names(g))
    if not parts:
        return None
    lines = [f"Curves that coincide (within a relative {rtol:g}; each has its own marker):"]
    lines += ["\n".join(textwrap.wrap(p, width, initial_indent="- ", subsequent_indent="  ")) for p in parts]
    return "\n".join(lines)


def draw_note(ax, text: str | None, loc: str = "best") -> None:
    """``text`` in a box inside the panel, where it covers the least data: the title of the panel's legend if it
    has one (so draw the legend first), else a box of its own."""
    if not text:
        return
    old = ax.get_legend()
    handles, labels, size = [], [], 7.0
    if old is not None:
        handles, labels = old.legend_handles, [t.get_text() for t in old.get_texts()]
        size = old.get_texts()[0].get_fontsize() if labels else size
    note = ax.legend(handles, labels, loc=loc, fontsize=size, title=text, title_fontsize=7, alignment="left",
                     framealpha=0.9)
    note.set_gid(NOTE)


def note_coinciding(ax, curves: dict, log: bool = False, value=lambda v: f"{v:.4g}", loc: str = "best"):
    """:func:`coinciding` and, if any, its note drawn in ``ax``; returns the groups."""
    groups = coinciding(curves, log)
    draw_note(ax, coincidence_note(curves, groups, value), loc)
    return groups


def plot_variants(ax, curves: dict, groups=(), labels: dict | None = None, lw: float = 2.0, ms: float = 5.0,
                  zorder: float = 3.0, **kw) -> dict:
    """Each variant's curve ``{variant: (x, y)}`` in its style; markers at ``MARKS`` staggered positions on a long
    curve (every point on a short one); in each of ``groups`` (curves that coincide) the first drawn widest with
    the largest markers, the last on top. Returns {variant: Line2D}."""
    rank = {v: (j, len(g)) for g in groups for j, v in enumerate(g)}
    n = len(curves)
    lines = {}
    for k, (var, (x, y)) in enumerate(curves.items()):
        npts = len(np.asarray(x))
        every = None
        if npts > 2 * MARKS:
            step = max(npts // MARKS, n)
            every = ((k * step) // n, step)
        j, m = rank.get(var, (0, 1))
        wide = (m - 1 - j) / max(m - 1, 1)  # 1 for the first of a group, 0 for the last (and for a lone curve)
        lines[var] = ax.plot(x, y, lw=lw + 3.0 * wide, ms=ms + 4.0 * wide, markevery=every, zorder=zorder + 0.01 * j,
                             gid=PRIMARY.format(var), label=(labels or {}).get(var), **style(var), **kw)[0]
    return lines
