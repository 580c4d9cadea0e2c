"""Generalisation report: ``python -m pso_payload.report.generalise SWEEP_DIR ... --out reports/generalise``.

Reads only the jobs' files (``summary.json``, ``evaluation.json``, ``evaluation.parquet`` of
``python -m pso_payload.evaluate``; no flight is rerun; jobs without a matching evaluation are
listed as not used, generalise/collect.py) and writes into ``--out`` (built in a temporary
directory and renamed into place):

* ``generalise.png/.pdf``: per layout family, box plots of the held-out J per variant and tuning
  mode (per-scenario K = 1, robust K > 1; all seeds' flights pooled) and of the two references,
  with the pooled collision rate and its 95 % Wilson interval above each box (log y when J spans
  more than 10x); next panel: the per-seed delivery and collision rates (one dot per seed) per
  family, variant and mode, the hand-set gains' rates as lines; last panel: training J (median over
  the job's K training scenarios) against the job's held-out median J, each layout family named. Every
  variant in its colour and marker (core/style.py); robust tuning (K > 1): hatched boxes, open points in the
  last panel;
* ``tradeoff.png/.pdf`` (:func:`tradeoff_figure`): per family, one point per tuning seed, held-out delivery against
  collision (issue 19's robust target shaded) and against the median delivery time;
* tables ``headline`` (per family, variant and mode: per-seed and pooled delivery and collision),
  ``comparisons`` (the per-seed tests, Holm per family: generalise/numbers.py), ``seeds`` (one row per
  seed), ``generalisation`` (pooled description and the references), ``pooled`` (scenario-level
  counts, no test), ``jobs`` (one row per job), ``not_used``; Markdown, CSV, LaTeX;
* ``README.md``: Findings, the headline table, then the detail (generalise/text.py, templates/README.md.j2),
  provenance last.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from ..core import cli
from ..core.figures import PRIMARY, pyplot, save_figure
from ..core.jobs import ReportInputError, rel_path
from ..core.output import atomic_dir
from ..core.planner_names import describe
from ..core.style import COLOR, LABEL, REFERENCE_COLOR, TARGET_REGION, style
from ..core.tables import fmt, rate_pct, write_table
from ..core.templates import render
from .collect import REFERENCE_LABEL, find_jobs, flights_frame, jobs_frame, mode_name
from .numbers import ALPHA, HAND_LABEL, ROBUST_TARGET, pooled, reference_rows, seed_table, seed_tests, summary_table
from .text import (answer_lines, training_lines, design_lines, findings, gap_lines, pooled_lines, pooled_rate, provenance,
                   reference_lines, seed_rate, status_line, test_lines)

FIGURE = "generalise"
TRADEOFF = "tradeoff"
ROBUST_HATCH = "///"  # a robust (K > 1) job's box is hatched, its point open; per-scenario (K = 1) plain and filled


def mode_marks(var: str, K: int) -> dict:
    """The variant's colour and marker (core/style.py); filled for per-scenario tuning (K = 1), open for robust."""
    st = style(var)
    return dict(color=st["color"], marker=st["marker"], ls="none", mfc=st["color"] if K <= 1 else "white")


def short_label(variant: str) -> str:
    """The variant's label for a tick; a baseline not in the paper gets a star."""
    return LABEL.get(variant, variant).replace(" (baseline)", "*")


def _log_if_wide(ax, values, axis: str = "y") -> None:
    v = np.asarray([x for x in values if np.isfinite(x) and x > 0])
    if v.size and v.max() > 10 * v.min():
        (ax.set_yscale if axis == "y" else ax.set_xscale)("log")


def figure(out: Path, jobs, table: pd.DataFrame, per_job: pd.DataFrame, seeds: pd.DataFrame) -> str:
    """The report's figure (module docstring); returns its stem."""
    plt = pyplot()
    from matplotlib.transforms import blended_transform_factory

    layouts = list(dict.fromkeys(table.layout))
    nbox = max(int((table.layout == lay).sum()) for lay in layouts)
    fig, axes = plt.subplots(1, len(layouts) + 2, figsize=(max(5.2, 0.95 * nbox + 1) * len(layouts) + 10.5, 5.0),
                             squeeze=False)
    axes = axes[0]
    refs = {lay: j for lay, _, j in reversed(reference_rows(jobs))}  # the first held-out setting per family
    for ax, lay in zip(axes, layouts):
        sub = table[table.layout == lay]
        boxes, labels, colours, rows = [], [], [], []
        for r in sub[sub.K > 0].itertuples():
            boxes.append(np.concatenate([j.rows("tuned").J.to_numpy(float) for j in jobs
                                         if (j.layout, j.variant, j.K) == (lay, r.variant, r.K)]))
            labels.append(f"{short_label(r.variant)}\nK = {r.K}")
            colours.append((COLOR.get(r.variant, "k"), ROBUST_HATCH if r.K > 1 else None, PRIMARY.format(r.variant)))
            rows.append(r)
        ref_rows = sub[sub.K == 0]
        for who, lab in REFERENCE_LABEL.items():
            r = ref_rows[ref_rows.variant == lab]
            if len(r) and lay in refs:
                boxes.append(refs[lay].rows(who).J.to_numpy(float))
                labels.append(lab.replace(" gains", "").replace("paper's ", "paper\n"))
                colours.append((REFERENCE_COLOR, None, None))
                rows.append(next(r.itertuples()))
        bp = ax.boxplot(boxes, patch_artist=True, widths=0.6, flierprops={"markersize": 2, "alpha": 0.5},
                        medianprops={"color": "k"})  # not the default orange: that is PSO-TVIW's
        for patch, (c, hatch, gid) in zip(bp["boxes"], colours):
            patch.set(facecolor=c, alpha=0.6, hatch=hatch, gid=gid)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
        _log_if_wide(ax, np.concatenate(boxes) if boxes else [])
        tr = blended_transform_factory(ax.transData, ax.transAxes)
        for i, r in enumerate(rows, start=1):
            ax.text(i, 1.01, f"{rate_pct(r.collision_rate)} %\n[{rate_pct(r.collision_low)}, "
                    f"{rate_pct(r.collision_high)}]", transform=tr, ha="center", va="bottom", fontsize=7)
        ax.set_title(f"'{lay}': held-out J (pooled collision rate, 95 % Wilson, above)", fontsize=9, pad=26)
        ax.set_ylabel("held-out J (every flight of every seed)")
        ax.grid(alpha=0.3, axis="y")
    seed_panel(axes[-2], seeds)
    sx = axes[-1]
    seen = set()
    for lay in layouts:
        for (var, K), g in per_job[per_job.layout == lay].groupby(["variant", "K"], sort=False):
            if K <= 0 or not len(g):
                continue
            lab = f"{short_label(var)}, {mode_name(K)}"
            sx.plot(g.train_J_median, g.J_median, ms=5.5, alpha=0.85, gid=PRIMARY.format(var),
                    label=None if lab in seen else lab, **mode_marks(var, K))
            seen.add(lab)
            sx.annotate(lay, (float(g.train_J_median.median()), float(g.J_median.median())), fontsize=7,
                        xytext=(6, 4), textcoords="offset points")
    vals = np.concatenate([per_job.train_J_median.to_numpy(float), per_job.J_median.to_numpy(float)])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if vals.size:
        lo, hi = vals.min() * 0.9, vals.max() * 1.1
        sx.plot([lo, hi], [lo, hi], color="k", lw=0.6, ls=":", label="held-out = training")
        _log_if_wide(sx, vals, "x")
        _log_if_wide(sx, vals, "y")
    sx.set(xlabel="training J (median over the job's K training scenarios)",
           ylabel="held-out median J (M scenarios)", title="training against held-out J, one point per job")
    sx.title.set_fontsize(9)
    sx.grid(alpha=0.3)
    sx.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out, FIGURE)
    return FIGURE


def tradeoff_figure(out: Path, seeds: pd.DataFrame) -> str:
    """``tradeoff.png/.pdf``: per family, one point per tuning seed: held-out delivery rate against collision rate
    (top; issue 19's robust target shaded) and against the median delivery time of the delivered flights (bottom);
    the hand-set gains as a grey cross. Returns the stem."""
    plt = pyplot()
    from matplotlib.patches import Rectangle

    layouts = list(dict.fromkeys(seeds.layout))
    fig, axes = plt.subplots(2, len(layouts), figsize=(4.6 * len(layouts), 8.2), squeeze=False)
    for col, lay in enumerate(layouts):
        top, bottom = axes[0, col], axes[1, col]
        top.add_patch(Rectangle((0, 100 * ROBUST_TARGET[0]), 100 * ROBUST_TARGET[1], 100 * (1 - ROBUST_TARGET[0]),
                                **TARGET_REGION, label="issue 19's robust target"))
        sub = seeds[seeds.layout == lay]
        for (var, K), g in sub.groupby(["variant", "K"], sort=False):
            lab = f"{short_label(var)}, {mode_name(K)}"
            top.plot(100 * g.collision_rate, 100 * g.delivery_rate, ms=6, alpha=0.85, gid=PRIMARY.format(var),
                     label=lab, **mode_marks(var, K))
            bottom.plot(g.delivery_time_median_s, 100 * g.delivery_rate, ms=6, alpha=0.85, gid=PRIMARY.format(var),
                        label=lab, **mode_marks(var, K))
        hand = (100 * sub.hand_set_collision_rate.median(), 100 * sub.hand_set_delivery_rate.median(),
                sub.hand_set_delivery_time_median_s.median())
        top.plot(hand[0], hand[1], marker="X", ms=9, color=REFERENCE_COLOR, ls="none", label=HAND_LABEL)
        bottom.plot(hand[2], hand[1], marker="X", ms=9, color=REFERENCE_COLOR, ls="none", label=HAND_LABEL)
        top.set(xlabel="held-out collision rate per seed [%]", ylabel="held-out delivery rate per seed [%]",
                xlim=(-2, 102), ylim=(-3, 103), title=f"'{lay}': delivery against collision, one point per seed")
        bottom.set(xlabel="median delivery time of the delivered flights [s]",
                   ylabel="held-out delivery rate per seed [%]", ylim=(-3, 103),
                   title=f"'{lay}': delivery against delivery time")
        for ax in (top, bottom):
            ax.title.set_fontsize(9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out, TRADEOFF)
    return TRADEOFF


def seed_panel(ax, seeds: pd.DataFrame) -> None:
    """Per-seed delivery (filled) and collision (open) rates per family, variant and mode; hand-set gains: lines."""
    cells = list(dict.fromkeys(zip(seeds.layout, seeds.variant, seeds.K)))
    rng = np.random.default_rng(0)  # jitter only: the dots of tied seeds stay visible
    for i, (lay, var, K) in enumerate(cells):
        g = seeds[(seeds.layout == lay) & (seeds.variant == var) & (seeds.K == K)]
        x = i + rng.uniform(-0.12, 0.12, len(g))
        m = mode_marks(var, 1)
        ax.plot(x - 0.2, 100 * g.delivery_rate, ms=4, gid=PRIMARY.format(var), label="delivered" if i == 0 else None,
                **m)
        ax.plot(x + 0.2, 100 * g.collision_rate, ms=4, gid=PRIMARY.format(var), label="collision" if i == 0 else None,
                **{**m, "mfc": "white"})
        for dx, col, ls in ((-0.2, "hand_set_delivery_rate", "-"), (0.2, "hand_set_collision_rate", ":")):
            ax.hlines(100 * g[col].median(), i + dx - 0.15, i + dx + 0.15, color=REFERENCE_COLOR, ls=ls)
    ax.set_xticks(range(len(cells)), [f"{lay}\n{short_label(v)}\nK = {K}" for lay, v, K in cells], fontsize=7)
    ax.set(ylabel="held-out rate per seed [%]", ylim=(-3, 103),
           title=f"per seed: delivered (left, filled), collision (right, open); grey: {HAND_LABEL}")
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)


def show_headline(t: pd.DataFrame) -> pd.DataFrame:
    """The README's first table: per family, variant and mode, and the hand-set gains."""
    t = t[(t.K > 0) | (t.variant == HAND_LABEL)]
    return pd.DataFrame({
        "family": t.layout, "gains": [LABEL.get(v, v) for v in t.variant],
        "tuning": [m if k > 0 else "hand-set" for m, k in zip(t["mode"], t.K)],
        "seeds": [int(j) if k > 0 else "–" for j, k in zip(t.jobs, t.K)],
        "delivered per seed, median [min–max]": [seed_rate(r, "delivery") if r.K > 0 else "–" for r in t.itertuples()],
        "delivered, pooled [95 % Wilson] (description)": [pooled_rate(r, "delivery") for r in t.itertuples()],
        "collision per seed, median [min–max]": [seed_rate(r, "collision") if r.K > 0 else "–"
                                                 for r in t.itertuples()],
        "collision, pooled [95 % Wilson] (description)": [pooled_rate(r, "collision") for r in t.itertuples()],
    })


def show_table(t: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "family": t.layout, "variant": [LABEL.get(v, v) for v in t.variant], "tuning": t["mode"], "jobs": t.jobs,
        "train objective (median)": [fmt(x, ".4g") for x in t.train_objective_median],
        "held-out J median": [fmt(x, ".4g") for x in t.J_median],
        "held-out J IQR": [f"{fmt(a, '.4g')} – {fmt(b, '.4g')}" for a, b in zip(t.J_q25, t.J_q75)],
        "delivered, pooled [95 % Wilson]": [pooled_rate(r, "delivery") for r in t.itertuples()],
        "collision, pooled [95 % Wilson]": [pooled_rate(r, "collision") for r in t.itertuples()],
        "min clearance [m] (median)": [fmt(x, ".2f") for x in t.min_clearance_m_median],
    })


def show_comparisons(c: pd.DataFrame) -> pd.DataFrame:
    if c.empty:
        return pd.DataFrame({"note": ["no test"]})
    return pd.DataFrame({
        "family": c.layout, "variant": [LABEL.get(v, v) for v in c.variant], "measure": c.measure,
        "a vs b": c.a + " vs " + c.b, "seeds": c.seeds,
        "per-seed median a / b": [f"{100 * x:.0f} / {100 * y:.0f} %" for x, y in zip(c.median_a, c.median_b)],
        "a higher / lower / tied": [f"{x} / {y} / {z}" for x, y, z in zip(c.a_higher, c.a_lower, c.ties)],
        "test": c.method, "p": [fmt(x, ".3g") for x in c.p], "p (Holm)": [fmt(x, ".3g") for x in c.p_holm],
        "verdict": [v.split("; ")[0] for v in c.verdict],
    })


def readme(jobs, not_used, table, tests, seeds, pool, per_job, flights, fig: str, tables: dict,
           roots: list[str]) -> str:
    ev = jobs[0].evaluation
    return render(__file__, "README.md.j2", leader=describe(jobs[0].planner), n_jobs=len(jobs),
                  n_not_used=len(not_used), held_out=ev.get("held_out"),
                  held_out_seeds=ev.get("held_out_seeds"), findings=findings(table, tests, seeds, ev.get("held_out")),
                  design=design_lines(jobs), status=status_line(per_job, flights), answer=answer_lines(table, seeds), training=training_lines(seeds),
                  tests=test_lines(tests), alpha=f"{ALPHA:g}", pooled=pooled_lines(pool), gaps=gap_lines(per_job),
                  references=reference_lines(table), figure=fig, tables=tables, n_rows=len(per_job),
                  not_used=not_used, provenance=provenance(jobs, roots))


def build_generalise_report(roots, out) -> dict:
    """Build the generalisation report into ``out`` atomically; returns what was written."""
    jobs, not_used = find_jobs(roots)
    if not jobs:
        raise ReportInputError(f"no complete job with a held-out evaluation under {', '.join(map(str, roots))} "
                               f"({len(not_used)} not used: " + "; ".join(sorted({r['reason'] for r in not_used}))
                               + ")")
    table, tests, seeds, pool, per_job = (summary_table(jobs), seed_tests(jobs), seed_table(jobs), pooled(jobs),
                                          jobs_frame(jobs))
    flights = flights_frame(jobs)
    out = Path(out)
    with atomic_dir(out) as tmp:
        fig = figure(tmp, jobs, table, per_job, seeds)
        tradeoff_figure(tmp, seeds)
        nu = pd.DataFrame(not_used, columns=["kind", "layout", "variant", "seed", "K", "path", "reason"])
        tables = {"headline": write_table(tmp, "headline", show_headline(table), show_headline(table),
                                          "Held-out delivery and collision per family, variant and tuning mode: per "
                                          "seed (the unit of the tests) and pooled (description)."),
                  "comparisons": write_table(tmp, "comparisons", tests, show_comparisons(tests),
                                             "Per-seed tests (Wilcoxon signed-rank on the seeds), Holm within each "
                                             "family."),
                  "seeds": write_table(tmp, "seeds", seeds, seeds, "One row per tuning seed."),
                  "generalisation": write_table(tmp, "generalisation", table, show_table(table),
                                                "Pooled held-out statistics (description) per family, variant and "
                                                "tuning mode, and the references (95 % Wilson intervals)."),
                  "pooled": write_table(tmp, "pooled", pool, pool, "Scenario-level counts per mode pair "
                                        "(description, no test)."),
                  "jobs": write_table(tmp, "jobs", per_job, per_job, "One row per job."),
                  "not_used": write_table(tmp, "not_used", nu, nu, "Jobs not used and why.")}
        (tmp / "README.md").write_text(readme(jobs, not_used, table, tests, seeds, pool, per_job, flights, fig,
                                              tables, [rel_path(r) for r in roots]))
    return {"jobs": len(jobs), "not_used": len(not_used), "rows": len(table), "tests": len(tests), "figure": fig}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.report.generalise", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep or job directories (summary.json found recursively)")
    ap.add_argument("--out", required=True, help="report directory, e.g. reports/generalise")
    a = ap.parse_args(argv)

    def build() -> str:
        info = build_generalise_report(a.dirs, a.out)
        return (f"generalisation report {a.out}: {info['jobs']} jobs, {info['not_used']} not used, {info['rows']} "
                f"table rows, {info['tests']} per-seed tests")

    return cli.run(ap.prog, build)


if __name__ == "__main__":
    raise SystemExit(main())
