"""Paper report, the summary sections generated from the numbers: gains against the paper, the statistics as a
whole, the per-layout summary against the paper, and SUMMARY.md (the headline numbers per layout, short enough
to paste into the project README)."""

import math

import numpy as np
import pandas as pd

from ..core import stats as rs
from ..core.style import GAINS, LABEL, ORDER
from ..core.tables import pct, rate, sig
from .numbers import PAPER_GAINS
from .text import PSO, fig3_claims, names, paired_rule, plural, top_success

SUMMARY_FILE = "SUMMARY.md"


def narrative_gains(gains: pd.DataFrame) -> list[str]:
    g = gains[gains.variant.isin(list(PAPER_GAINS))]
    if g.empty:
        return []
    ratios_m = np.concatenate([g[f"{k}_mean"] / g[f"{k}_paper"] for k in GAINS[:3]])
    ratios_t = np.concatenate([g[f"{k}_mean"] / g[f"{k}_paper"] for k in GAINS[3:]])
    close = lambda r: bool(np.all(np.abs(np.log(r)) < np.log(1.25)))  # noqa: E731
    text = []
    for name, r in (("repulsion gains k_m", ratios_m), ("attraction gains k_t", ratios_t)):
        text.append(f"our mean {name} are {r.min():.2g} to {r.max():.2g} times the paper's "
                    f"({'within 25 %: reproduced' if close(r) else 'not reproduced'})")
    cvs = np.concatenate([g[f"{k}_std"] / g[f"{k}_mean"] for k in GAINS]).astype(float)
    cv = float(np.median(cvs[np.isfinite(cvs)])) if np.isfinite(cvs).any() else math.nan  # one seed: no spread
    spread = (f" The median coefficient of variation over seeds is {cv:.2f}" +
              (", so the optimum is poorly identified by J." if cv > 0.25 else ".")) if math.isfinite(cv) else ""
    return [f"* **Gains.** Over {names(sorted(set(g.variant), key=ORDER.index))} (all layouts): " + "; ".join(text)
            + "." + spread + " docs/model.md §2 explains why the paper's values are not expected here (they depend on "
            "leader dynamics and units the paper does not give)."]


def separated(stats: pd.DataFrame, scope: str | None = None, value: str = "J") -> pd.DataFrame:
    """Comparisons that tell two variants apart: significant after Holm and outside J's numerical error."""
    t = stats[(stats.value == value) & stats.tested & stats.significant & ~stats.within_error]
    return t if scope is None else t[t.family == scope]


def _order(r) -> str:
    lo, hi = (r.a, r.b) if r.effect < 0 else (r.b, r.a)
    return f"{LABEL.get(lo, lo)} < {LABEL.get(hi, hi)} (Holm p = {r.p_holm:.3g})"


def narrative_stats(stats: pd.DataFrame) -> list[str]:
    if stats.empty:
        return []
    tested = stats[stats.tested]
    sig_rows = tested[tested.significant]
    apart = sig_rows[~sig_rows.within_error]
    within = stats[stats.within_error]
    weak = stats[~stats.can_reach]
    lines = [f"* **Statistics.** {len(stats)} paired comparisons (Wilcoxon signed-rank on the non-zero differences, "
             f"two-sided, the method per comparison in the stats table, Holm-corrected within each scope and value; "
             f"effect size = matched-pairs rank-biserial r of a - b, negative = a lower); "
             f"{len(stats) - len(tested)} could not be tested (fewer than {rs.MIN_PAIRS} non-identical pairs), "
             f"{len(sig_rows)} of {len(tested)} tested are significant at {rs.ALPHA}, {len(apart)} of them outside J's "
             f"numerical error; {len(within)} comparisons of J are within numerical error (not ranked); "
             f"{len(weak)} cannot reach significance at their n whatever the data (exact smallest p 2/2^n not below "
             f"the most lenient Holm step open to them, {rs.ALPHA}/j: j = m, the tested comparisons of the family, "
             "minus the others that can pass the steps before it)."]
    for r in apart.itertuples():
        lines.append(f"  * {r.family}, {r.value}: {r.verdict} (r = {r.effect:+.2f}, {r.a_lower}/{r.n} pairs lower).")
    for r in sig_rows[sig_rows.within_error].itertuples():
        lines.append(f"  * {r.family}, {r.value}: {LABEL.get(r.a, r.a)} vs {LABEL.get(r.b, r.b)} is significant "
                     f"(Holm p = {r.p_holm:.3g}) but {r.verdict}.")
    if len(stats) > len(apart):
        lines.append("  * Every other comparison cannot tell the variants apart (not significant, within numerical "
                     "error, or too few pairs): the seeds do not separate those variants.")
    return lines


def _layout_facts(lay: str, res: pd.DataFrame, lays: pd.DataFrame, stats: pd.DataFrame, f3: dict) -> dict:
    r = res[res.layout == lay].set_index("variant")
    row = lays.set_index("layout").loc[lay]
    fin = f3["final_median"]
    pso = [v for v in PSO if v in fin]
    apart = separated(stats, lay)
    return {"r": r, "row": row, "top": top_success(r), "apart": apart,
            "claims": fig3_claims(fin, pso, paired_rule(stats, lay)) if "classic" in pso and len(pso) > 1 else ""}


def _top(f: dict) -> str:
    """The highest success rate against J*: one variant, the variants that tie for it, or none."""
    r, top = f["r"], f["top"]
    if not top:
        return "none (no run within 0.1 % of J*)"
    k = rate(*r.loc[top[0], ["successes", "n", "success_low", "success_high"]])
    return f"{names(top)} {k}" if len(top) == 1 else f"tied at {k}: {names(top)}"


def _headline(lay: str, f: dict, df_lay: pd.DataFrame) -> str:
    """One layout in SUMMARY.md; its clearance and numerical error are pooled medians over all its final flights."""
    r, row = f["r"], f["row"]
    seeds = f"{row['seeds_min']}" if row["seeds_min"] == row["seeds_max"] else f"{row['seeds_min']}-{row['seeds_max']}"
    src = ("reference" if row["J_star_source"] == "reference" else
           "best run, beat the reference" if row["run_beat_reference"] else "best run, no reference")
    apart = "; ".join(_order(x) for x in f["apart"].itertuples()) or "none"
    m = r["collision_margin_m"].median()
    below = int(r["below_margin"].sum())
    reached, n_final = int(r["delivered"].sum()), int(r["n"].sum())
    arrive = (f"delivered (1 ms status reached): {reached} of {n_final}"
              + (" (**none**: every J here is that of a flight not delivered at the horizon)" if not reached else ""))
    err = df_lay["J_rel_error"].median() if "J_rel_error" in df_lay else math.nan
    clear = df_lay["min_clearance_m"]
    return (f"* **`{lay}`** ({seeds} seed{'' if seeds == '1' else 's'} x {plural(len(r), 'variant')}): {arrive}; "
            f"J* = {row['J_star']:.1f} m s^2 ({src}); highest success rate (within 0.1 % of J*): {_top(f)}; "
            "median gap: " + ", ".join(f"{LABEL.get(v, v)} {pct(r.loc[v, 'gap_median'], 2)}" for v in r.index)
            + f"; significant and outside J's numerical error (pooled median over the {len(df_lay)} flights "
            f"{pct(err, 2)}): {apart}; speed floor {pct(row['best_run_floor_share'], 2)} of the best run's eq (24) J; "
            f"final-flight clearance (pooled over the {len(clear)} flights) median {sig(clear.median())} m, "
            f"min {sig(clear.min())} m"
            + (f" (margin {sig(m)} m, " + ("kept by every final flight)" if below == 0 else f"{below} below it)")
               if math.isfinite(m) else "") + ".")


def summary_against_paper(layouts: list[str], res: pd.DataFrame, lays: pd.DataFrame, stats: pd.DataFrame,
                          f3s: dict) -> list[str]:
    """Per layout: the paper's Fig. 3 claims and whether the data can answer them."""
    lines = []
    for lay in layouts:
        f = _layout_facts(lay, res, lays, stats, f3s[lay])
        apart = f["apart"]
        told = ("the seeds separate " + "; ".join(_order(x) for x in apart.itertuples()) if len(apart) else
                "no two variants are told apart (every difference is not significant, within numerical error or "
                "untestable at this n)")
        lines.append(f"* **`{lay}`.** " + (f"Fig. 3 claims: {f['claims']}. " if f["claims"] else "")
                     + f"Paired tests on J: {told}. Highest success rate: {_top(f)}.")
    return lines


def summary_md(layouts: list[str], res: pd.DataFrame, lays: pd.DataFrame, stats: pd.DataFrame, f3s: dict,
               command: str, df: pd.DataFrame, found: list[str], found_table: str) -> str:
    """SUMMARY.md: the Findings and their table (findings.py), then the headline numbers per layout, generated from
    the same numbers (medians pooled over a layout's final flights)."""
    lines = [f"<!-- generated by `{command}` from the jobs' files; do not edit by hand -->", "", "**Findings**", ""]
    lines += [f"* {x}" for x in found] + ["", found_table.rstrip("\n"), "", "**Per layout**", ""]
    lines += [_headline(lay, _layout_facts(lay, res, lays, stats, f3s[lay]), df[df.layout == lay])
              for lay in layouts]
    pooled = separated(stats, "all layouts")
    if len(layouts) > 1:
        lines.append("* **All layouts pooled** (paired on layout and seed): significant and outside numerical error: "
                     + ("; ".join(_order(x) for x in pooled.itertuples()) or "none") + ".")
    return "\n".join(lines) + "\n"
