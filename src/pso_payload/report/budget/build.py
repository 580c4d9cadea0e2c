"""Budget study: ``python -m pso_payload.report.budget SWEEP_DIR ... --out reports/budget``.

Reads only the jobs' ``summary.json`` and ``convergence.parquet`` (never reruns a flight) and
writes, into ``--out`` (built in a temporary directory and renamed into place):

* ``budget_<layout>.png/.pdf``: (a) median best J and (b) success rate against evaluations, one
  line per optimiser (the paper's variants solid, baselines dashed), 95 % Wilson intervals on (b);
* tables ``budget_results`` (layout, variant, evaluations: n, median and IQR of the best J,
  successes, rate, Wilson interval, where the numbers come from) and ``evaluations_needed``
  (the smallest study budget at which a variant's success rate reaches each ``--target``);
* ``README.md``: Findings first (per layout at the paper's budget, 5,000 evaluations, and at 4x it: who has
  the highest success rate, ties named, and whether Fisher's exact test separates it from each other
  optimiser, Holm over those comparisons; the delivery counts), the ``headline`` table, then the detail.

Delivery: the share of runs whose final flight is delivered (budget/numbers.py: only values of a job of that
budget have a flight; the 1 ms status where recorded).

Best J at a budget B. A job of budget ``particles x iterations`` = B gives its final global best.
For a variant whose trajectory does not depend on the total budget (``Entry.budget_prefix``:
classic, SAPSO, DE, CMA-ES, random; proved bitwise by tests/optim/test_prefix.py) a longer job
also gives B: its global best after B evaluations (row B / particles - 1 of its convergence
table; a run that stopped early keeps its final best). A job of budget B itself wins over a
prefix of a longer one (they are equal anyway).

Success: best J within ``--tolerance`` (default 0.1 %) of the layout's best known J, J* = the
value in ``--best-known FILE`` ({layout: J}) if given, else the best J of any run of the study
on that layout (the README says which). Intervals are 95 % Wilson score intervals
(``scipy.stats.binomtest(...).proportion_ci(method="wilson")``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

from ..core import cli
from ..core.figures import AUX, PRIMARY, coincidence_note, coinciding, draw_note, plot_variants, pyplot, save_figure
from ..core.jobs import ReportInputError, rel_path
from ..core.output import atomic_dir
from ..core.style import LABEL, layouts_of, style, variants_of
from ..core.tables import fmt, write_table
from .collect import find_jobs
from .numbers import (
    PAPER_BUDGET, TARGETS, TOLERANCE, best_at_budgets, best_known, delivery, evaluations_needed, interval, summarise,
)
from .text import readme


# --------------------------------------------------------------------------- figure


def figure(out: Path, layout: str, res: pd.DataFrame, tolerance: float, paper_budget: int = PAPER_BUDGET) -> str:
    """(a) median best J and (b) success rate against evaluations, one line per optimiser in its style
    (core/style.py); curves that coincide drawn apart and named in the panel (core/figures.py)."""
    plt = pyplot()
    stem = f"budget_{layout}"
    sub = res[res.layout == layout]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.4))
    names = variants_of(sub)
    rows = {var: sub[sub.variant == var].sort_values("evaluations") for var in names}
    med = {var: (g.evaluations.to_numpy(float), g.J_median.to_numpy(float)) for var, g in rows.items()}
    rate = {var: (g.evaluations.to_numpy(float), g.success_rate.to_numpy(float)) for var, g in rows.items()}
    groups = {"a": coinciding(med), "b": coinciding(rate)}
    plot_variants(ax, med, groups["a"], lw=1.5, ms=4,
                  labels={var: f"{LABEL.get(var, var)} (n = {g.n.max()})" for var, g in rows.items()})
    for i, (var, g) in enumerate(rows.items()):
        x = g.evaluations * 1.04 ** (i - (len(names) - 1) / 2)  # side by side, so the intervals stay readable
        _, caps, bars = bx.errorbar(x, g.success_rate, yerr=[g.success_rate - g.wilson_low,
                                                             g.wilson_high - g.success_rate],
                                    capsize=2, elinewidth=0.8, ms=4, gid=PRIMARY.format(var), **style(var))
        for a in (*caps, *bars):  # the intervals: the variant's colour, not its curve
            a.set_gid(AUX.format(var))
    ticks = sorted(set(sub.evaluations))
    jstar = float(sub.J_star.iloc[0])
    ax.axhline(jstar, color="k", lw=0.6, ls=":")
    for a in (ax, bx):
        a.set_xscale("log")
        a.set_xticks(ticks, [f"{t:,}" for t in ticks])
        a.minorticks_off()
        a.axvline(paper_budget, color="0.5", lw=0.6, ls=":")
        a.set_xlabel("evaluations (closed-loop flights)")
        a.grid(alpha=0.3)
    ax.set(ylabel="median best J", title=f"(a) median best J (dotted: J* = {jstar:.1f})")
    bx.set(ylabel="success rate", ylim=(-0.03, 1.03),
           title=f"(b) share of runs within {100 * tolerance:g} % of J* (95 % Wilson intervals)")
    ax.legend(fontsize=8)
    draw_note(ax, coincidence_note(med, groups["a"], lambda v: f"{v:.1f}"))
    draw_note(bx, coincidence_note(rate, groups["b"], lambda v: f"{100 * v:.0f} %"))
    fig.suptitle(f"Budget study, layout '{layout}' (dotted vertical: the paper's {paper_budget} evaluations)")
    fig.tight_layout()
    save_figure(fig, out, stem)
    return stem


# --------------------------------------------------------------------------- report


def build_budget_report(roots, out, budgets, best_known_file: str | None = None, tolerance: float = TOLERANCE,
                        targets=TARGETS, paper_budget: int = PAPER_BUDGET) -> dict:
    """Build the budget report into ``out`` atomically; returns what was written."""
    jobs, not_used = find_jobs(roots)
    df = best_at_budgets(jobs, sorted(budgets), not_used)
    if df.empty:
        raise ReportInputError(f"no complete job under {', '.join(map(str, roots))} gives any of the budgets "
                               f"{sorted(budgets)}")
    jstar, source = best_known(df, best_known_file)
    res = summarise(df, jstar, tolerance)
    need = evaluations_needed(res, targets)
    out = Path(out)
    with atomic_dir(out) as tmp:
        figs = [figure(tmp, lay, res, tolerance, paper_budget) for lay in layouts_of(res)]
        shown = show_results(res)
        nu = pd.DataFrame(not_used, columns=["layout", "variant", "seed", "particles", "iterations", "path", "reason"])
        head = res[res.evaluations.isin([paper_budget, 4 * paper_budget])]
        tables = {"headline": write_table(tmp, "headline", head, show_headline(head), "Success and delivery at "
                                          "the paper's budget and 4x it (95 % Wilson intervals)."),
                  "budget_results": write_table(tmp, "budget_results", res, shown, "Best J per layout, variant and "
                                                "budget (median over seeds), success rate and 95 % Wilson interval."),
                  "evaluations_needed": write_table(tmp, "evaluations_needed", need, show_needed(need, targets),
                                                    "Smallest study budget at which the success rate reaches "
                                                    "each target (– = not within the study's budgets)."),
                  "runs": write_table(tmp, "runs", df, df, "Every (layout, variant, seed, budget) value used."),
                  "not_used": write_table(tmp, "not_used", nu, nu, "Jobs not used (failed, incomplete, duplicates).")}
        text = readme(res, need, df, jobs, not_used, jstar, source, tolerance, targets, figs, tables,
                      [rel_path(r) for r in roots], paper_budget)
        (tmp / "README.md").write_text(text)
    return {"jobs": len(jobs), "values": len(df), "not_used": len(not_used), "figures": figs, "tables": list(tables)}


def show_headline(res: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "layout": res.layout, "evaluations": [f"{b:,}" for b in res.evaluations],
        "variant": res.variant.map(lambda v: LABEL.get(v, v)), "runs": res.n,
        "success [95 % Wilson]": [interval(r) for r in res.itertuples()],
        "delivered [95 % Wilson]": [delivery(r) for r in res.itertuples()],
        "median J": [fmt(x, ".1f") for x in res.J_median],
    })


def show_results(res: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "layout": res.layout, "variant": res.variant.map(lambda v: LABEL.get(v, v)), "evaluations": res.evaluations,
        "n": res.n, "median J": [fmt(x, ".1f") for x in res.J_median],
        "J IQR": [f"{fmt(a, '.1f')} – {fmt(b, '.1f')}" for a, b in zip(res.J_q25, res.J_q75)],
        "success [95 % Wilson]": [interval(r) for r in res.itertuples()],
        "delivered [95 % Wilson]": [delivery(r) for r in res.itertuples()],
        "stopped early": res.stopped_early, "from a longer job": res.from_prefix,
    })


def needed_cell(x: float, not_run: str, most: int) -> str:
    """``5000``; ``≤ 20000 (10000 not run)`` where a smaller study budget was not run; ``> most`` if never."""
    if not math.isfinite(x):
        return f"> {most}"
    return f"≤ {x:.0f} ({', '.join(not_run.split(','))} not run)" if not_run else fmt(x, ".0f")


def show_needed(need: pd.DataFrame, targets) -> pd.DataFrame:
    shown = pd.DataFrame({"layout": need.layout, "variant": need.variant.map(lambda v: LABEL.get(v, v))})
    for t in targets:
        shown[f"evaluations for {100 * t:g} % success"] = [
            needed_cell(x, nr, m) for x, nr, m in zip(need[f"evaluations_for_{t:g}"], need[f"not_run_below_{t:g}"],
                                                      need.max_evaluations)]
    return shown


def parse_budgets(text: str) -> list[int]:
    try:
        values = sorted({int(x) for x in text.split(",") if x.strip()})
    except ValueError:
        raise argparse.ArgumentTypeError(f"--budgets must be comma-separated integers, got {text!r}") from None
    if not values or values[0] < 1:
        raise argparse.ArgumentTypeError(f"--budgets must be integers >= 1, got {text!r}")
    return values


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.report.budget", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep directories of the budget study (summary.json found recursively)")
    ap.add_argument("--out", required=True, help="report directory, e.g. reports/budget")
    ap.add_argument("--budgets", type=parse_budgets, default=parse_budgets("500,1000,2000,5000,10000,20000"),
                    help="comma-separated evaluation budgets (default 500,1000,2000,5000,10000,20000)")
    ap.add_argument("--best-known", help="JSON file {layout: best known J}; default: best J of any run in the study")
    ap.add_argument("--tolerance", type=float, default=TOLERANCE, help="success: J <= J* (1 + tolerance); 0.001")
    ap.add_argument("--paper-budget", type=int, default=PAPER_BUDGET,
                    help="the budget the README's pick is for (and 4x it); default the paper's 5000")
    a = ap.parse_args(argv)
    if not (0 <= a.tolerance < 1):
        ap.error(f"--tolerance must lie in [0, 1), got {a.tolerance}")

    def build() -> str:
        info = build_budget_report(a.dirs, a.out, a.budgets, a.best_known, a.tolerance, paper_budget=a.paper_budget)
        return (f"budget report {a.out}: {info['jobs']} jobs, {info['values']} (run, budget) values, "
                f"{info['not_used']} not used, {len(info['figures'])} figures")

    return cli.run(ap.prog, build)


if __name__ == "__main__":
    raise SystemExit(main())
