"""Budget study, README text generated from the numbers (numbers.py), the prose in templates/README.md.j2."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from ... import __version__
from ..core.stats import wilson
from ..core.style import IN_PAPER, LABEL, variants_of
from ..core.templates import render
from .numbers import interval


def _lab(v: str) -> str:
    """The label, marked where the variant is not in the paper."""
    label = LABEL.get(v, v)
    if v in IN_PAPER:
        return label
    return label.replace("(baseline)", "(baseline, not in the paper)") if "(baseline)" in label else f"{label} (not in the paper)"


def _ranked(g: pd.DataFrame) -> pd.DataFrame:
    """Highest success rate first, then the lower median J."""
    return g.sort_values(["success_rate", "J_median"], ascending=[False, True])


def _separable(a, b) -> bool:
    return a.wilson_low > b.wilson_high


def _verdict(r: list) -> tuple[str, list]:
    """Sentence on whether the first of a ranking is separated from the rest, and the ones it is not."""
    if len(r) < 2:
        return "", []
    best, name = r[0], LABEL.get(r[0].variant, r[0].variant)
    tied = [x for x in r[1:] if not _separable(best, x)]
    if not tied:
        return f" {name}'s interval lies above every other's.", []
    return (f" {name} ranks first, but its interval overlaps those of "
            f"{', '.join(LABEL.get(x.variant, x.variant) for x in tied)}: with {best.n} runs the study does not "
            "separate them.", tied)


def _ranking(r: list) -> str:
    return "; ".join(f"{_lab(x.variant)} {interval(x)}, median J {x.J_median:.1f}" for x in r) + "."


def pick_at(res: pd.DataFrame, budget: int) -> list[str]:
    """The README's answer for one budget: the ranking per layout, pooled over layouts, and the pick."""
    at = res[res.evaluations == budget]
    if at.empty:
        return [f"* **{budget:,} evaluations:** not in this study."]
    lines = [f"* **{budget:,} evaluations**"]
    absent = [v for v in variants_of(res) if v not in set(at.variant)]
    if absent:
        lines.append(f"  * no run at this budget: {', '.join(_lab(v) for v in absent)} (not ranked)")
    final = []
    for lay, g in at.groupby("layout", sort=False):
        final = list(_ranked(g).itertuples())
        lines.append(f"  * `{lay}`: {_ranking(final)}{_verdict(final)[0]}")
    layouts = sorted(set(at.layout))
    if len(layouts) > 1:
        pooled = []
        for var, g in at.groupby("variant", sort=False):
            if set(g.layout) != set(layouts):
                continue  # pooled only over variants run on every layout
            k, n = int(g.successes.sum()), int(g.n.sum())
            lo, hi = wilson(k, n)
            pooled.append({"variant": var, "successes": k, "n": n, "success_rate": k / n, "wilson_low": lo,
                           "wilson_high": hi, "J_median": float(g.J_median.mean())})
        final = list(_ranked(pd.DataFrame(pooled)).itertuples()) if pooled else []
        if final:
            lines.append(f"  * pooled over {', '.join(f'`{x}`' for x in layouts)} (median J: mean over layouts): "
                         f"{_ranking(final)}{_verdict(final)[0]}")
    if final:
        best, (_, tied) = final[0], _verdict(final)
        name = LABEL.get(best.variant, best.variant)
        if best.successes == 0:
            lines.append(f"  * **At {budget:,} evaluations no optimiser reached J* in any run**; the lowest median J "
                         f"is {name}'s.")
        else:
            lines.append(f"  * **Pick at {budget:,}: {name}**" + (
                f" (or {', '.join(LABEL.get(x.variant, x.variant) for x in tied)}: the data do not tell them apart)"
                if tied else "") + ".")
    return lines


def shown_roots(roots: list[str], limit: int = 6) -> str:
    """The report's input directories for its header; many job directories of one sweep are counted, not listed."""
    if len(roots) <= limit:
        return " ".join(roots)
    groups: dict[str, int] = {}
    for r in roots:
        parent = str(Path(r).parent) if "=" in Path(r).name else r  # a Hydra job directory: name holds overrides
        groups[parent] = groups.get(parent, 0) + (1 if parent != r else 0)
    return " ".join(f"{g}/<{n} job directories>" if n else g for g, n in groups.items())


def needed_lines(need: pd.DataFrame, targets) -> list[str]:
    """Per target and layout: the optimisers that reach it, fewest evaluations first, and those that never do."""
    lines = []
    for t in targets:
        col, nr = f"evaluations_for_{t:g}", f"not_run_below_{t:g}"
        for lay, g in need.groupby("layout", sort=False):
            ok = g[g[col].apply(math.isfinite)].sort_values(col)
            never = ", ".join(LABEL.get(v, v) for v in g[~g.variant.isin(ok.variant)].variant)
            lines.append(f"* `{lay}`, {100 * t:g} %: " + (", ".join(
                f"{LABEL.get(r.variant, r.variant)} {'≤ ' if r[nr] else ''}{r[col]:,.0f}" for _, r in ok.iterrows())
                or "no optimiser") + (f"; never within the study: {never}" if len(ok) < len(g) else "") + ".")
    return lines


def missing_budgets(res: pd.DataFrame, budgets: list[int]) -> tuple[list[str], bool, bool]:
    """(one phrase per layout and variant with budgets not run, whether NGOpt lacks budgets below its runs,
    whether other budgets are missing)."""
    gaps, ngopt_small, others = [], False, False
    for (lay, var), g in res.groupby(["layout", "variant"], sort=False):
        missing = [b for b in budgets if b not in set(g.evaluations)]
        if missing:
            gaps.append(f"{LABEL.get(var, var)} on `{lay}` has no run at {', '.join(f'{b:,}' for b in missing)}")
            small = [b for b in missing if var == "ngopt" and b < g.evaluations.min()]  # where its choice fails
            ngopt_small, others = ngopt_small or bool(small), others or len(small) < len(missing)
    return gaps, ngopt_small, others


def readme(res, need, df, jobs, not_used, jstar, source, tolerance, targets, figs, tables, roots,
           paper_budget: int) -> str:
    budgets = sorted(set(res.evaluations))
    commits = pd.Series([j.get("git_commit") for j in jobs]).value_counts(dropna=False)
    gaps, ngopt_small, others = missing_budgets(res, budgets)
    early = res[(res.stopped_early > 0) & (res.evaluations == res.evaluations.max())]
    return render(__file__, "README.md.j2", roots=shown_roots(roots), version=__version__,
                  commits=[f"`{c}` ({n})" for c, n in commits.items()], budgets=", ".join(f"{b:,}" for b in budgets),
                  n_jobs=len(jobs), n_values=len(df), n_prefix=int(res.from_prefix.sum()),
                  tolerance=f"{100 * tolerance:g}",
                  source=source, jstar=[f"`{lay}` J* = {v:.2f}" for lay, v in jstar.items()], gaps=gaps,
                  ngopt_small=ngopt_small, others=others,
                  early=[f"{LABEL.get(r.variant, r.variant)} on `{r.layout}` in {r.stopped_early} of {r.n} runs"
                         for r in early.itertuples()],
                  paper_budget=paper_budget, picks=[*pick_at(res, paper_budget), *pick_at(res, 4 * paper_budget)],
                  targets=" and ".join(f"{100 * t:g} %" for t in targets), tables=tables,
                  needed=needed_lines(need, targets), not_used=not_used,
                  figures=[{"stem": stem, "layout": stem[len("budget_"):], "variants": ", ".join(
                      _lab(v) for v in variants_of(res[res.layout == stem[len("budget_"):]]))} for stem in figs])
