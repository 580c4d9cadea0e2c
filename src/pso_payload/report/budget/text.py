"""Budget study, README text generated from the numbers (numbers.py), the prose in templates/README.md.j2."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ... import __version__
from ..core.lines import fit_sentences, wrap_markdown
from ..core.stats import fisher_exact, holm, top_tied, wilson
from ..core.style import IN_PAPER, LABEL, variants_of
from ..core.templates import render
from .numbers import delivery, interval


def _lab(v: str) -> str:
    """The label, marked where the variant is not in the paper."""
    label = LABEL.get(v, v)
    if v in IN_PAPER:
        return label
    return label.replace("(baseline)", "(baseline, not in the paper)") if "(baseline)" in label else f"{label} (not in the paper)"


ALPHA = 0.05
MAX_FINDINGS = 10


def names(rows) -> str:
    """'A', 'A and B', 'A, B and C' of the rows' variant labels."""
    labs = [LABEL.get(r.variant, r.variant) for r in rows]
    return labs[0] if len(labs) == 1 else ", ".join(labs[:-1]) + " and " + labs[-1]


@dataclass(frozen=True)
class Separation:
    """The optimisers sharing the highest success rate at one budget and layout, and Fisher's exact test of
    that rate against each other optimiser's, Holm over those comparisons (``others``: (row, Holm p))."""

    top: list
    others: list

    @property
    def apart(self) -> list:
        return [r for r, p in self.others if p < ALPHA]

    @property
    def close(self) -> list:
        return [(r, p) for r, p in self.others if p >= ALPHA]


def separation(g: pd.DataFrame) -> Separation:
    """Top (ties named, not ranked) and the test of the top's success count against every other's."""
    rows = list(g.sort_values("J_median").itertuples())
    top = top_tied(rows, key=lambda r: r.success_rate)
    lead = top[0] if top else None
    others = [r for r in rows if r not in top]
    p = holm([fisher_exact(lead.successes, lead.n, r.successes, r.n) for r in others]) if others else []
    return Separation(top, list(zip(others, [float(x) for x in p])))


def separation_text(sep: Separation) -> str:
    """Sentence: who has the highest success rate (ties named) and whether Fisher's test separates it."""
    t = sep.top[0]
    if t.successes == 0:
        return f"no optimiser reached J* in any run ({names(sep.top)}: 0/{t.n} each)"
    share = (f"{names(sep.top)} share the highest success rate, {t.successes}/{t.n}" if len(sep.top) > 1 else
             f"{names(sep.top)} has the highest success rate, {interval(t)}")
    if not sep.others:
        return f"{share}; there is no other optimiser to compare"
    m = len(sep.others)
    test = f"Fisher's exact test (Holm over {m})"
    if not sep.close:
        return f"{share}, separated from every other by {test}, Holm p <= {max(p for _, p in sep.others):.3g}"
    low = min(p for _, p in sep.close)
    if not sep.apart:
        return f"{share}; {test} separates it from none of the other {m} (Holm p >= {low:.3g})"
    return (f"{share}; {test} separates it from {len(sep.apart)}, not from {names([r for r, _ in sep.close])} "
            f"(Holm p >= {low:.3g})")


def _ranking(rows) -> list[str]:
    """One sub-bullet per optimiser: success, delivery, median J (in the order given: no rank among ties)."""
    return [f"    * {_lab(x.variant)}: success {interval(x)}; delivered {delivery(x)}; median J {x.J_median:.1f}"
            for x in rows]


def _pooled(at: pd.DataFrame, layouts: list[str]) -> pd.DataFrame:
    pooled = []
    for var, g in at.groupby("variant", sort=False):
        if set(g.layout) != set(layouts):
            continue  # pooled only over variants run on every layout
        k, n = int(g.successes.sum()), int(g.n.sum())
        dk, dn = int(g.delivered.sum()), int(g.n_status.sum())
        lo, hi = wilson(k, n)
        dlo, dhi = wilson(dk, dn)
        pooled.append({"variant": var, "successes": k, "n": n, "success_rate": k / n, "wilson_low": lo,
                       "wilson_high": hi, "delivered": dk, "n_status": dn, "delivery_rate": dk / dn if dn else
                       math.nan, "delivery_low": dlo, "delivery_high": dhi, "J_median": float(g.J_median.mean())})
    return pd.DataFrame(pooled)


def pick_at(res: pd.DataFrame, budget: int) -> list[str]:
    """The README's answer for one budget: per layout, pooled over layouts, and the pick (module docstring)."""
    at = res[res.evaluations == budget]
    if at.empty:
        return [f"* **{budget:,} evaluations:** not in this study."]
    lines = [f"* **{budget:,} evaluations**"]
    absent = [v for v in variants_of(res) if v not in set(at.variant)]
    if absent:
        lines.append(f"  * no run at this budget: {', '.join(_lab(v) for v in absent)} (not ranked)")
    final = None
    for lay, g in at.groupby("layout", sort=False):
        final = g
        lines.append(f"  * `{lay}`: {separation_text(separation(g))}.")
        lines += _ranking(g.sort_values(["success_rate", "J_median"], ascending=[False, True]).itertuples())
    layouts = sorted(set(at.layout))
    if len(layouts) > 1:
        final = _pooled(at, layouts)
        if len(final):
            lines.append(f"  * pooled over {', '.join(f'`{x}`' for x in layouts)} (median J: mean over layouts): "
                         f"{separation_text(separation(final))}.")
            lines += _ranking(final.sort_values(["success_rate", "J_median"], ascending=[False, True]).itertuples())
    if final is not None and len(final):
        sep = separation(final)
        if sep.top[0].successes == 0:
            low = top_tied(list(final.itertuples()), key=lambda r: round(r.J_median, 1), best=min)
            lines.append(f"  * **At {budget:,} evaluations no optimiser reached J* in any run**; the lowest median J "
                         f"is {names(low)}'s{' (tied)' if len(low) > 1 else ''}.")
        else:
            close = [r for r, _ in sep.close]
            lines.append(f"  * **Pick at {budget:,}: {names(sep.top)}**" + (
                f" (or {names(close)}: Fisher's exact test does not separate them from it, n = {sep.top[0].n} runs)"
                if close else "") + ".")
    return lines


def findings(res: pd.DataFrame, paper_budget: int, tolerance: float) -> list[str]:
    """At most ten sentences: per budget (the paper's and 4x) and layout, the success and delivery counts."""
    out = []
    for b in (paper_budget, 4 * paper_budget):
        at = res[res.evaluations == b]
        for lay, g in at.groupby("layout", sort=False):
            out.append(f"At {b:,} evaluations on `{lay}` (n = {int(g.n.max())} runs each), success = J within "
                       f"{100 * tolerance:g} % of J*: {separation_text(separation(g))}.")
            groups: dict[tuple, list] = {}
            for r in g.sort_values("variant").itertuples():
                key = (int(r.delivered), int(r.n_status))
                groups.setdefault(key, []).append(r)
            parts = [f"{k}/{n} {names(rows)}" if n else f"not known for {names(rows)} (no flight at {b:,})"
                     for (k, n), rows in sorted(groups.items(), key=lambda t: (-(t[0][0] / t[0][1]) if t[0][1]
                                                                             else 1, t[0]))]
            out += fit_sentences(parts, f"Delivered at {b:,} on `{lay}` (final flight reached, 1 ms status where recorded): ")
    if len(out) > MAX_FINDINGS:
        out = out[:MAX_FINDINGS - 1] + ["Further budgets and layouts: see below."]
    return out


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
    return wrap_markdown(render(__file__, "README.md.j2", roots=shown_roots(roots), version=__version__,
                  commits=[f"`{c}` ({n})" for c, n in commits.items()], budgets=", ".join(f"{b:,}" for b in budgets),
                  n_jobs=len(jobs), n_values=len(df), n_prefix=int(res.from_prefix.sum()),
                  tolerance=f"{100 * tolerance:g}",
                  source=source, jstar=[f"`{lay}` J* = {v:.2f}" for lay, v in jstar.items()], gaps=gaps,
                  ngopt_small=ngopt_small, others=others,
                  early=[f"{LABEL.get(r.variant, r.variant)} on `{r.layout}` in {r.stopped_early} of {r.n} runs"
                         for r in early.itertuples()],
                  paper_budget=paper_budget, picks=[*pick_at(res, paper_budget), *pick_at(res, 4 * paper_budget)],
                  findings=findings(res, paper_budget, tolerance), headline=tables.get("headline", ""),
                  targets=" and ".join(f"{100 * t:g} %" for t in targets), tables=tables,
                  needed=needed_lines(need, targets), not_used=not_used,
                  figures=[{"stem": stem, "layout": stem[len("budget_"):], "variants": ", ".join(
                      _lab(v) for v in variants_of(res[res.layout == stem[len("budget_"):]]))} for stem in figs]))
