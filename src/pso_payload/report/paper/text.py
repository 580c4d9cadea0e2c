"""Paper report, README text generated from the numbers: one section per layout (what matches the paper, what
does not, and where the variants cannot be told apart). The summary sections are in summary.py."""

import math

import pandas as pd

from ..core import best_known as ref
from ..core import delivery as dl
from ..core import stats as rs
from ..core.style import IN_PAPER, LABEL
from ..core.tables import pct, rate, sig
from .fig_errors import REL_BAND, TINY_FRACTION
from .numbers import FLIGHT_STATUSES

PSO = ("classic", "tviw", "sapso")
GRAZE_M = 0.05  # a final flight closer than this to an obstacle "grazes" it (README text)
SETTLE_BAND_M = 0.25  # per-axis settling: last time |e_axis| > this (the simulator's settling band)


def plural(n: int, word: str) -> str:
    """'1 seed', '2 seeds'."""
    return f"{n} {word}" + ("" if n == 1 else "s")


def names(vs) -> str:
    """'a', 'a and b', 'a, b and c' with the variants' labels."""
    vs = [LABEL.get(v, v) for v in vs]
    if not vs:
        return "none"
    return vs[0] if len(vs) == 1 else ", ".join(vs[:-1]) + " and " + vs[-1]


def stat_row(stats: pd.DataFrame, scope: str, value: str, a: str, b: str):
    r = stats[(stats.family == scope) & (stats.value == value) & (((stats.a == a) & (stats.b == b)) |
                                                                  ((stats.a == b) & (stats.b == a)))]
    return None if r.empty else r.iloc[0]


def stat_phrase(stats: pd.DataFrame, scope: str, value: str, a: str, b: str) -> str:
    """The paired comparison of a and b in words: within numerical error beats any test result. The effect size
    printed is r of a - b (negative = a lower), whichever order the stats table holds the pair in."""
    r = stat_row(stats, scope, value, a, b)
    if r is None:
        return ""
    effect = r.effect if r.a == a else -r.effect  # rank-biserial r is antisymmetric: r(b - a) = -r(a - b)
    if r.within_error and not (r.tested and r.n_nonzero == 0):
        return (f"within numerical error (|median difference| {abs(r.median_diff):.3g} < {r.numerical_error:.3g} "
                "m s^2): not ranked")
    if not r.tested:
        return f"too few seeds for a test, {r.note}"
    if r.n_nonzero == 0:
        return "identical in every pair"
    weak = "" if r.can_reach else f"; {r.power_note}"
    return (("significant" if r.significant else "not significant")
            + f" (Wilcoxon {r.method}, Holm p = {r.p_holm:.3g}, r = {effect:+.2f}{weak})")


def paired_rule(stats: pd.DataFrame, scope: str, value: str = "J"):
    """The one rule for "within numerical error" (core/stats.compare_variants: |median of the paired differences|
    below the comparison's numerical error), as ``tie(a, b) -> bool`` for the pairs of ``scope``."""
    def tie(a: str, b: str) -> bool:
        r = stat_row(stats, scope, value, a, b)
        return bool(r is not None and r.within_error)
    return tie


def _apart(fin: dict, tie, a: str, b: str) -> bool:
    """a and b can be ranked on their medians: the medians differ and the paired rule does not call them tied."""
    return fin[a] != fin[b] and not (tie is not None and tie(a, b))


def fig3_ranking(fin: dict, tie=None) -> str:
    """Median final J per variant, lowest first, each marked against the lowest where the paired rule (``tie``,
    :func:`paired_rule`) puts the two within numerical error, or where their medians are equal."""
    order = sorted(fin, key=fin.get)
    low = order[0]
    parts = [f"{LABEL.get(low, low)} {fin[low]:.1f}"]
    for v in order[1:]:
        rel = f"+{pct((fin[v] - fin[low]) / abs(fin[low]))}" if fin[low] else ""
        same = "" if _apart(fin, tie, v, low) else f", within numerical error of {LABEL.get(low, low)}"
        parts.append(f"{LABEL.get(v, v)} {fin[v]:.1f} ({rel}{same})")
    return ", ".join(parts)


def fig3_claims(fin: dict, pso: list[str], tie=None) -> str:
    """Each of the paper's two Fig. 3 claims (classic ends highest, SAPSO lowest) checked on its own, on the median
    final J; a claim whose deciding pair is within numerical error by the paired rule (``tie``: :func:`paired_rule`,
    the rule of the stats table) or has equal medians is neither held nor refuted."""
    claims = judge_claims(fin, pso, tie)
    out = "; ".join(f"{c} ({'as the paper says' if h else 'unlike the paper'})" if h is not None else
                    f"{c} (within numerical error of {r}: cannot be told apart)" for c, h, r in claims)
    verdict = claims_verdict([h for _, h, _ in claims])
    return f"{out}: {verdict}" if verdict else out


def judge_claims(fin: dict, pso: list[str], tie=None) -> list[tuple[str, bool | None, str | None]]:
    """(the claim as found, held: True / False / None = not judged, the rival it cannot be told from) per claim."""
    top, low = max(pso, key=fin.get), min(pso, key=fin.get)

    def judge(who: str, extreme: str, pick):
        others = [v for v in pso if v != who]
        rival = (pick(others, key=fin.get) if others else None) if who == extreme else extreme
        if rival is not None and not _apart(fin, tie, who, rival):
            return None, LABEL.get(rival, rival)
        return who == extreme, None

    claims = []
    held, rival = judge("classic", top, max)
    text = ("classic PSO ends highest among the PSO variants" if top == "classic" else
            f"classic PSO does not end highest ({LABEL.get(top, top)} does)")
    claims.append((text, held, rival))
    if "sapso" in pso:
        held, rival = judge("sapso", low, min)
        text = "SAPSO ends lowest" if low == "sapso" else f"SAPSO does not end lowest ({LABEL.get(low, low)} does)"
        claims.append((text, held, rival))
    return claims


def claims_verdict(held: list) -> str:
    """The two Fig. 3 claims in one phrase (``held``: True, False or None = within numerical error, per claim)."""
    if len(held) < 2:
        return ""
    n_held = sum(h is True for h in held)
    n_tied = sum(h is None for h in held)
    if not n_tied:
        return {2: "both claims hold", 1: "one of the two claims holds", 0: "neither claim holds"}[n_held] + \
            " on the medians (whether the seeds separate them: the paired tests)"
    if n_tied == 2:
        return "both claims are within numerical error: neither can be judged"
    return ("one claim holds on the medians" if n_held else "neither claim holds on the medians") + \
        ", one is within numerical error"


def _seconds(x: float) -> str:
    return f"{x:.1f} s" if math.isfinite(x) else "never"


def narrative_statuses(df_lay: pd.DataFrame, res: pd.DataFrame) -> str:
    """How the final flights ended, every status counted (the results table has the same per variant), and their
    clearance against the collision margin."""
    counts = {s: int(res[s].sum()) for s in FLIGHT_STATUSES if s in res}
    said = ", ".join(f"{n} {s}" for s, n in counts.items() if n) or "none"
    failures = sum(counts.get(s, 0) for s in ("collision", "diverged", "stuck", "swing"))
    text = (f"* **Final flights** ({len(df_lay)}, one per job): {said}"
            + (f"; {counts.get('timeout', 0)} ended at the horizon without settling at the target"
               if counts.get("timeout") else "")
            + (f"; {failures} failed (penalised in J)" if failures else "") + ".")
    margin = df_lay["collision_margin_m"].dropna().unique() if "collision_margin_m" in df_lay else []
    clear = df_lay["min_clearance_m"]
    if len(margin) != 1 or float(margin[0]) < GRAZE_M:  # no margin (paper_literal): how many graze an obstacle
        grazing = int((clear < GRAZE_M).sum())
        text += (f" {grazing} of {len(df_lay)} final flights pass within {GRAZE_M * 100:.0f} cm of an obstacle"
                 + (" (J = int t |e| dt rewards reaching the target early, not clearance)." if grazing else "."))
    if len(margin) == 1:
        m = float(margin[0])
        below = int(res["below_margin"].sum())
        odd = int(res["below_margin_not_collision"].sum())
        text += (f" Minimum clearance of the final flights: median {sig(clear.median())} m, smallest "
                 f"{sig(clear.min())} m, against a collision margin of {sig(m)} m: "
                 + ("every final flight kept the margin." if below == 0 else
                    f"{plural(below, 'final flight')} came closer than the margin"
                    + (" (each a collision, as it must be)." if odd == 0 else
                       f", {odd} of them without the status collision (inconsistent: check the jobs).")))
    return text


def narrative_reference(bk, file: str | None, res: pd.DataFrame, df_lay: pd.DataFrame) -> list[str]:
    """Where J* comes from, the success rates and the optimality gaps of one layout."""
    r = res.set_index("variant")
    gaps = ref.gap(dl.counted_objective(df_lay), bk.J_star)
    lines = [f"* **Best known J.** {bk.sentence(file)}.",
             "* **Success rate** (final J within 0.1 % of J*, 95 % Wilson interval): "
             + "; ".join(f"{LABEL.get(v, v)} " + rate(*r.loc[v, ["successes", "n", "success_low", "success_high"]])
                         for v in r.index)
             + (f". {highest(r)}" if r["successes"].max() else ". No run of any variant reached J* within 0.1 %")
             + ". Median optimality gap (J - J*) / J*: "
             + ", ".join(f"{LABEL.get(v, v)} {pct(r.loc[v, 'gap_median'])}" for v in r.index)
             + f"; {int((gaps > 0.01).sum())} of {len(gaps)} runs end more than 1 % above J* (another basin, or not "
             "converged: the thin lines of Fig. 3a)."]
    return lines


def top_success(r: pd.DataFrame) -> list[str]:
    """The variants with the highest success rate (several when they tie); empty when none succeeded."""
    if not len(r) or not r["successes"].max():
        return []
    best = r["success_rate"].max()
    return [v for v in r.index if r.loc[v, "success_rate"] == best]


def highest(r: pd.DataFrame) -> str:
    """'Highest: X' for one top variant, 'Tied highest at k/n: X, Y and Z' when several share the top rate."""
    top = top_success(r)
    if len(top) == 1:
        return f"Highest: {LABEL.get(top[0], top[0])}"
    counts = {(int(r.loc[v, "successes"]), int(r.loc[v, "n"])) for v in top}
    at = "{}/{}".format(*counts.pop()) if len(counts) == 1 else pct(r.loc[top[0], "success_rate"])
    return f"Tied highest at {at}: {names(top)} (no one variant is highest)"


def narrative_floor(bk_row: pd.Series) -> str:
    """The share of the optimum's J that the speed floor fixes (one sentence per layout)."""
    if not math.isfinite(bk_row["best_run_floor_share"]):
        return "* **Speed floor.** Not recorded by these jobs."
    return (f"* **Speed floor.** The ideal straight flight at the leader's limits has J_floor = "
            f"{bk_row['J_floor']:.1f} m s^2 (eq 24 alone): {pct(bk_row['best_run_floor_share'])} of the best run's "
            f"eq (24) part of J ({bk_row['best_run']}, J_time = {bk_row['best_run_J_time']:.1f}), "
            f"{pct(bk_row['floor_share_median'])} in the median run; the rest is what the gains decide.")


def narrative_pruning(res: pd.DataFrame, df_lay: pd.DataFrame) -> str:
    """How many flights pruning stopped, per variant, and the share of the flown particle-steps they took."""
    r = res.set_index("variant")
    if not r["evaluations"].sum() or df_lay["pruned_evaluations"].isna().any():
        return "* **Pruning.** Not recorded by these jobs."
    some = [v for v in r.index if r.loc[v, "pruned_evaluations"]]
    none = [v for v in r.index if not r.loc[v, "pruned_evaluations"]]
    total = int(r["pruned_evaluations"].sum())
    parts = [f"{total} of {int(r['evaluations'].sum())} evaluations ({pct(total / r['evaluations'].sum())})."]
    if some:
        parts.append("; ".join(f"{LABEL.get(v, v)} {int(r.loc[v, 'pruned_evaluations'])} "
                               f"({pct(r.loc[v, 'pruned_share'])} of its evaluations), "
                               f"{pct(r.loc[v, 'pruned_steps_share'])} of its flown particle-steps" for v in some) + ".")
    if none:
        parts.append(f"None pruned: {names(none)}.")
    return ("* **Pruning** (flights stopped once their running J passed the optimiser's bound; their J is a lower "
            "bound, never used as a value here): " + " ".join(parts))


def narrative_power(layout: str, stats: pd.DataFrame, n_seeds: int) -> str:
    """Whether the paired tests of J on this layout can reach significance under Holm for some data at this n."""
    t = stats[(stats.family == layout) & (stats.value == "J")]
    m = int(t["tested"].sum())
    reach = int(t["can_reach"].sum())
    head = f"* **Power.** {plural(n_seeds, 'seed')} per variant, {plural(len(t), 'paired comparison')} of J"
    if len(t) == 0:
        return f"* **Power.** {plural(n_seeds, 'seed')} per variant, one variant: nothing to compare."
    if m == 0:
        return (head + f"; none could be tested: each has fewer than {rs.MIN_PAIRS} non-identical pairs (a two-sided "
                f"exact Wilcoxon test on n pairs cannot give p below 2/2^n, {rs.min_p(rs.MIN_PAIRS - 1):.3g} at "
                f"n = {rs.MIN_PAIRS - 1}).")
    thr = rs.ALPHA / m
    return (head + f" ({m} tested, Holm over {m}: its first step needs the smallest p below {rs.ALPHA:g}/{m} = "
            f"{thr:.3g}, its last step a p below {rs.ALPHA:g}); the smallest exact p at n = {n_seeds} is "
            f"2/2^{n_seeds} = {rs.min_p(n_seeds):.3g}, so {reach} of {len(t)} comparisons can reach significance "
            "for some data (each one's smallest exact p below the most lenient Holm step open to it)"
            + ("" if reach == len(t) else " (the others are marked in the stats table)") + ".")


def narrative_layout(layout: str, df_lay: pd.DataFrame, res: pd.DataFrame, stats: pd.DataFrame, f3: dict, f4: dict,
                     s5: dict, s6: dict, bk, bk_row: pd.Series, file: str | None) -> list[str]:
    r = res.set_index("variant")
    err = {v: r.loc[v, "J_rel_error_median"] for v in r.index}
    lines = [narrative_statuses(df_lay, res), *narrative_reference(bk, file, res, df_lay)]
    fin = f3["final_median"]
    order = sorted(fin, key=fin.get)
    spread = (fin[order[-1]] - fin[order[0]]) / abs(fin[order[0]]) if fin[order[0]] else math.nan
    tie = paired_rule(stats, layout)
    lines.append("* **Fig. 3.** Median final global-best J [m s^2], lowest first: " + fig3_ranking(fin, tie)
                 + (f" (highest minus lowest: {pct(spread, 2)} of J)" if len(order) > 1 else "") + ". J's numerical "
                 "error (median relative error against dt = 1 ms without early stop): "
                 + ", ".join(f"{LABEL.get(v, v)} {pct(err[v])}" for v in r.index) + "." + _large_errors(df_lay)
                 + (" The y axis is logarithmic (the curves span more than a factor 10)." if f3["log"] else ""))
    pso = [v for v in PSO if v in fin]
    if "classic" in pso and len(pso) > 1:
        tail = "; ".join(f"classic vs {LABEL[v]}: {stat_phrase(stats, layout, 'J', 'classic', v)}"
                         for v in pso if v != "classic")
        lines.append("  The paper says classic PSO ends with the highest fitness and SAPSO does best. Here "
                     + fig3_claims(fin, pso, tie) + f". Paired over seeds (final J of the best gains): {tail}.")
    baselines = [v for v in fin if v not in IN_PAPER]
    if baselines and pso:
        best_pso = min(pso, key=fin.get)
        lines.append(f"  Baselines (not in the paper) against the best PSO variant ({LABEL[best_pso]}, "
                     f"{fin[best_pso]:.1f}): " + "; ".join(
                         f"{LABEL.get(v, v)} ends at {fin[v]:.1f}, {'below' if fin[v] < fin[best_pso] else 'above'} it, "
                         f"{stat_phrase(stats, layout, 'J', v, best_pso)}" for v in baselines) + ".")
    lines.append(narrative_power(layout, stats, int(r["n"].min())))
    lines += [narrative_floor(bk_row), narrative_pruning(res, df_lay)]
    lines.append(_fig4_sentence(r, f4))
    for fig, conv, what in (("Fig. 5", s5, "payload"), ("Fig. 6", s6, "quadrotor")):
        lines.append(_convergence_sentence(fig, conv, what))
    st = {v: r.loc[v, "settling_time_s_median"] for v in r.index}
    if "classic" in st and any(v in st for v in ("tviw", "sapso")):
        both = [v for v in ("tviw", "sapso") if v in st]
        less = [v for v in both if st[v] < st["classic"]]
        settled = {v: int(r.loc[v, "n"] - r.loc[v, "not_settled"]) for v in st}
        few = [v for v in ["classic", *both] if 0 < settled[v] < rs.MIN_PAIRS]
        lines.append(f"* **Settling time** (median over the seeds that settled, payload within {SETTLE_BAND_M} m; "
                     "k/n = seeds that settled): "
                     + ", ".join(f"{LABEL.get(v, v)} " + (f"{st[v]:.2f} s ({settled[v]}/{int(r.loc[v, 'n'])})"
                                                          if math.isfinite(st[v]) else
                                                          f"never settled (0/{int(r.loc[v, 'n'])})") for v in st) + ".")
        lines.append("  The paper says SAPSO and PSO-TVIW settle sooner than classic PSO: here, on those medians, "
                     + _does(less, [v for v in both if v not in less])
                     + (f"; the median{'s' if len(few) > 1 else ''} of {names(few)} rest{'' if len(few) > 1 else 's'}"
                        f" on fewer than {rs.MIN_PAIRS} settled seeds" if few else "") + ". Paired over seeds (a flight that never settled counts at the horizon): "
                     + "; ".join(f"{LABEL[v]} vs classic: {stat_phrase(stats, layout, 'settling_time_s', v, 'classic')}"
                                 for v in both) + " (settling time has no measured numerical error).")
    return lines


LARGE_ERROR = 0.01  # a final flight whose J differs by more than 1 % at dt = 1 ms is named in the text


def _large_errors(df_lay: pd.DataFrame) -> str:
    if "J_rel_error" not in df_lay:
        return ""
    big = df_lay[df_lay["J_rel_error"] > LARGE_ERROR].sort_values("J_rel_error", ascending=False)
    if big.empty:
        return ""
    worst = big.iloc[0]
    return (f" **{len(big)} of {plural(len(df_lay), 'final flight')} {'has' if len(big) == 1 else 'have'} a J error "
            f"above {pct(LARGE_ERROR)}** "
            f"(largest {pct(worst['J_rel_error'])}: {LABEL.get(worst['variant'], worst['variant'])} seed "
            f"{int(worst['seed'])}, J = {worst['J']:.1f} against {worst['J_ref']:.1f} at dt = 1 ms without early "
            "stop): their J is not reproducible at a smaller step (the comparisons use each cell's median error; "
            "the results table gives the largest).")


def _fig4_sentence(r: pd.DataFrame, f4: dict) -> str:
    clear = {v: r.loc[v, "min_clearance_m_median"] for v in r.index}
    ferr = {v: r.loc[v, "final_error_m_median"] for v in r.index}
    paper = {v: clear[v] for v in clear if v in IN_PAPER}  # the paper's claim is about its variants
    text = "* **Fig. 4.**"
    if "sapso" in paper and len(paper) > 1:
        text += (" The paper says SAPSO's path passes closer to the obstacles and ends nearer the target. Median "
                 "minimum clearance: " + ", ".join(f"{LABEL.get(v, v)} {sig(clear[v])} m" for v in clear)
                 + f"; SAPSO {'is' if min(paper, key=paper.get) == 'sapso' else 'is not'} the closest of the paper's "
                 "variants. Median final payload error: " + ", ".join(f"{LABEL.get(v, v)} {sig(ferr[v])} m" for v in ferr)
                 + f"; SAPSO {'is' if min(paper, key=ferr.get) == 'sapso' else 'is not'} the smallest of the paper's "
                 "variants.")
    ca = {v: c for v, c in f4["closest"].items() if c is not None}
    if ca:
        text += (" Closest approach of the representative flights (zoomed panels): " + "; ".join(
            f"{LABEL.get(v, v)} {sig(c['clearance'])} m ({c['part']}) to obstacle {c['obstacle']} ({c['kind']}, "
            f"{'moving' if c['moving'] else 'fixed'}) at t = {c['t']:.1f} s" for v, c in ca.items()) + ".")
    return text


def _convergence_sentence(fig: str, conv: dict, what: str) -> str:
    per = "; ".join(f"{LABEL.get(v, v)} " + ", ".join(f"{a} {_seconds(conv[v][a])}" for a in "xyz") for v in conv)
    tiny = sorted({a for c in conv.values() for a in c["tiny"]})
    judged = [v for v in conv if all(math.isfinite(conv[v][a]) for a in "xyz")]
    z_first = [v for v in judged if conv[v]["z"] < min(conv[v]["x"], conv[v]["y"])]
    never = len(conv) - len(judged)
    return (f"* **{fig}.** Per-axis convergence of the {what} error, judged relative to each axis's initial error: "
            f"time after which |e_axis| stays within {100 * REL_BAND:.0f} % of |e_axis(0)| (representative seeds): "
            f"{per}."
            + (f" Axis {', '.join(tiny)} starts with an error below {100 * TINY_FRACTION:.0f} % of |e(0)| and is judged "
               f"against {100 * REL_BAND:.0f} % of |e(0)| instead." if tiny else "")
            + f" The paper says z converges faster than x and y: true for {len(z_first)} of {len(conv)} variants"
            + (f" ({never} with an axis that never converges)" if never else "") + ".")


def _does(yes: list[str], no: list[str]) -> str:
    verb = lambda vs, neg: ("do" if len(vs) > 1 else "does") + (" not" if neg else "")  # noqa: E731
    parts = [f"{names(vs)} {verb(vs, neg)}" for vs, neg in ((yes, False), (no, True)) if vs]
    return ", ".join(parts)
