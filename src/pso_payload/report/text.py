"""Report stage, README text generated from the numbers (what matches the paper, what does not)."""

import math

import numpy as np
import pandas as pd

from . import stats as rs
from .inputs import GAINS, GRAZE_M, IN_PAPER, LABEL, ORDER, PAPER_GAINS, SETTLE_BAND_M
from .tables import FLIGHT_STATUSES, sig


def _names(vs) -> str:
    vs = [LABEL.get(v, v) for v in vs]
    return vs[0] if len(vs) == 1 else ", ".join(vs[:-1]) + " and " + vs[-1]


def _stat_phrase(stats: pd.DataFrame, scope: str, value: str, a: str, b: str) -> str:
    r = stats[(stats.family == scope) & (stats.value == value) & (((stats.a == a) & (stats.b == b)) |
                                                                  ((stats.a == b) & (stats.b == a)))]
    if r.empty:
        return ""
    r = r.iloc[0]
    if not r.tested:
        return f"too few seeds for a test, {r.note}"
    return ("significant" if r.significant else "not significant") + f" (Wilcoxon, Holm p = {r.p_holm:.3g}, r = {r.effect:+.2f})"


def narrative_layout(layout: str, df_lay: pd.DataFrame, res: pd.DataFrame, stats: pd.DataFrame, f3: dict, s5: dict,
                     s6: dict) -> list[str]:
    lines = [narrative_statuses(df_lay, res)]
    fin = f3["final_median"]
    order = sorted(fin, key=fin.get)
    spread = (fin[order[-1]] - fin[order[0]]) / abs(fin[order[0]]) if fin[order[0]] else math.nan
    lines.append("* **Fig. 3.** Median final global-best J, lowest first: "
                 + ", ".join(f"{LABEL.get(v, v)} {fin[v]:.1f}" for v in order)
                 + (f" (highest minus lowest: {100 * spread:.2g} % of J)" if len(order) > 1 else "") + "."
                 + (" The y axis is logarithmic (the curves span more than a factor 10)." if f3["log"] else ""))
    pso = [v for v in ("classic", "tviw", "sapso") if v in fin]
    if "classic" in pso and len(pso) > 1:
        others = [v for v in pso if v != "classic"]
        tail = "; ".join(f"classic vs {LABEL[v]}: {_stat_phrase(stats, layout, 'J', 'classic', v)}" for v in others)
        lines.append("  The paper says classic PSO ends with the highest fitness and SAPSO does best. Here "
                     + fig3_claims(fin, pso) + ". "
                     + (f"Paired over seeds (final J of the best gains): {tail}." if tail else ""))
    baselines = [v for v in fin if v not in IN_PAPER]
    if baselines and pso:
        best_pso = min(pso, key=fin.get)
        lines.append(f"  Baselines (not in the paper) against the best PSO variant ({LABEL[best_pso]}, "
                     f"{fin[best_pso]:.1f}): " + "; ".join(
                         f"{LABEL.get(v, v)} ends at {fin[v]:.1f}, {'below' if fin[v] < fin[best_pso] else 'above'} it, "
                         f"{_stat_phrase(stats, layout, 'J', v, best_pso)}" for v in baselines) + ".")
    r = res.set_index("variant")
    grazing = int((df_lay["min_clearance_m"] < GRAZE_M).sum())
    clear = {v: r.loc[v, "min_clearance_m_median"] for v in r.index}
    ferr = {v: r.loc[v, "final_error_m_median"] for v in r.index}
    paper_clear = {v: clear[v] for v in clear if v in IN_PAPER}  # the paper's claim is about its variants
    if "sapso" in paper_clear and len(paper_clear) > 1:
        closest = min(paper_clear, key=paper_clear.get)
        lines.append("* **Fig. 4.** The paper says SAPSO's path passes closer to the obstacles and ends nearer the "
                     "target. Median minimum clearance: " + ", ".join(f"{LABEL.get(v, v)} {sig(clear[v])} m" for v in clear)
                     + f"; SAPSO {'is' if closest == 'sapso' else 'is not'} the closest of the paper's variants. Median "
                     "final payload error: " + ", ".join(f"{LABEL.get(v, v)} {sig(ferr[v])} m" for v in ferr)
                     + f"; SAPSO {'is' if min(paper_clear, key=ferr.get) == 'sapso' else 'is not'} the smallest of "
                     "the paper's variants. "
                     + f"{grazing} of {len(df_lay)} final flights pass within {GRAZE_M * 100:.0f} cm of an obstacle"
                     + (" (J = int t |e| dt rewards reaching the target early, not clearance)." if grazing else "."))
    for fig, settle, what in (("Fig. 5", s5, "payload"), ("Fig. 6", s6, "quadrotor")):
        settled = [v for v in settle if all(math.isfinite(settle[v][a]) for a in "xyz")]
        z_first = [v for v in settled if settle[v]["z"] < min(settle[v]["x"], settle[v]["y"])]
        per = "; ".join(f"{LABEL.get(v, v)} " + ", ".join(f"{a} {_seconds(settle[v][a])}" for a in "xyz")
                        for v in settle)
        lines.append(f"* **{fig}.** Time after which the {what} error stays within {SETTLE_BAND_M} m per axis "
                     f"(representative seeds): {per}. The paper says z converges faster than x and y: "
                     f"true for {len(z_first)} of {len(settle)} variants.")
    st = {v: r.loc[v, "settling_time_s_median"] for v in r.index}
    if "classic" in st and any(v in st for v in ("tviw", "sapso")):
        both = [v for v in ("tviw", "sapso") if v in st]
        less = [v for v in both if st[v] < st["classic"]]
        lines.append(f"* **Settling time** (median over the seeds that settled, payload within {SETTLE_BAND_M} m): "
                     + ", ".join(f"{LABEL.get(v, v)} " + (f"{st[v]:.2f} s" if math.isfinite(st[v]) else "never settled")
                                 for v in st)
                     + ". The paper says SAPSO and PSO-TVIW settle sooner than classic PSO: here "
                     + _does(less, [v for v in both if v not in less]) + ". "
                     + "; ".join(f"{LABEL[v]} vs classic: {_stat_phrase(stats, layout, 'settling_time_s', v, 'classic')}"
                                 for v in both) + ".")
    return lines


def fig3_claims(fin: dict, pso: list[str]) -> str:
    """Each of the paper's two Fig. 3 claims (classic ends highest, SAPSO lowest) checked on its own."""
    top, low = max(pso, key=fin.get), min(pso, key=fin.get)
    claims = [("classic PSO ends highest among the PSO variants" if top == "classic" else
               f"classic PSO does not end highest ({LABEL.get(top, top)} does)", top == "classic")]
    if "sapso" in pso:
        claims.append(("SAPSO ends lowest" if low == "sapso" else
                       f"SAPSO does not end lowest ({LABEL.get(low, low)} does)", low == "sapso"))
    text = "; ".join(f"{c} ({'as the paper says' if held else 'unlike the paper'})" for c, held in claims)
    if len(claims) < 2:
        return text
    held = sum(h for _, h in claims)
    verdict = {2: "both claims hold", 1: "one of the two claims holds", 0: "neither claim holds"}[held]
    return f"{text}: {verdict}"


def _seconds(x: float) -> str:
    return f"{x:.1f} s" if math.isfinite(x) else "never"


def narrative_statuses(df_lay: pd.DataFrame, res: pd.DataFrame) -> str:
    """How the final flights ended, every status counted (the results table has the same per variant)."""
    counts = {s: int(res[s].sum()) for s in FLIGHT_STATUSES if s in res}
    said = ", ".join(f"{n} {s}" for s, n in counts.items() if n) or "none"
    failures = sum(counts.get(s, 0) for s in ("collision", "diverged", "stuck", "swing"))
    return (f"* **Final flights** ({len(df_lay)}, one per job): {said}"
            + (f"; {counts.get('timeout', 0)} ended at the horizon without settling at the target"
               if counts.get("timeout") else "")
            + (f"; {failures} failed (penalised in J)" if failures else "") + ".")


def _does(yes: list[str], no: list[str]) -> str:
    verb = lambda vs, neg: ("do" if len(vs) > 1 else "does") + (" not" if neg else "")  # noqa: E731
    parts = [f"{_names(vs)} {verb(vs, neg)}" for vs, neg in ((yes, False), (no, True)) if vs]
    return ", ".join(parts)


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
    return [f"* **Gains.** Over {_names(sorted(set(g.variant), key=ORDER.index))} (all layouts): " + "; ".join(text)
            + "." + spread + " docs/model.md §2 explains why the paper's values are not expected here (they depend on "
            "leader dynamics and units the paper does not give)."]


def narrative_stats(stats: pd.DataFrame) -> list[str]:
    if stats.empty:
        return []
    tested = stats[stats.tested]
    sig = tested[tested.significant]
    lines = [f"* **Statistics.** {len(stats)} paired comparisons (Wilcoxon signed-rank, two-sided, Holm-corrected "
             f"within each scope and value; effect size = matched-pairs rank-biserial r of a - b, negative = a "
             f"lower); {len(stats) - len(tested)} could not be tested (fewer than {rs.MIN_PAIRS} non-identical pairs), "
             f"{len(sig)} of {len(tested)} tested are significant at {rs.ALPHA}."]
    for r in sig.itertuples():
        lines.append(f"  * {r.family}, {r.value}: {r.verdict} (r = {r.effect:+.2f}, {r.a_lower}/{r.n} pairs lower).")
    if len(tested) > len(sig):
        lines.append("  * Every other tested difference is **not significant**: the seeds do not separate those "
                     "variants.")
    return lines


