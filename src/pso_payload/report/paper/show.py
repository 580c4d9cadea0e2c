"""Paper report, the formatted (Markdown and LaTeX) views of the tables in numbers.py."""

import math

import pandas as pd

from ..core.style import GAINS, LABEL, label
from ..core.tables import fmt, pct, rate, sig
from .numbers import FLIGHT_STATUSES, PAPER_GAINS


def show_results(t: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "layout": t.layout, "variant": t.variant.map(label), "n": t.n,
        "J median [m s^2]": [fmt(x, ".1f") for x in t.J_median],
        "J IQR": [f"{fmt(a, '.1f')} – {fmt(b, '.1f')}" for a, b in zip(t.J_q25, t.J_q75)],
        "gap to J* (median, IQR)": [f"{pct(m)} ({pct(a)} – {pct(b)})" for m, a, b in zip(t.gap_median, t.gap_q25,
                                                                                       t.gap_q75)],
        "success (within 0.1 % of J*) [95 % CI]": [rate(k, n, lo, hi) for k, n, lo, hi in
                                                   zip(t.successes, t.n, t.success_low, t.success_high)],
        "delivered [95 % CI]": [rate(k, n, lo, hi) for k, n, lo, hi in
                                zip(t.delivered, t.n, t.delivered_low, t.delivered_high)],
        "status changed at 1 ms": t.changed_at_fine_step,
        "J rel. error (median / max)": [f"{pct(a)} / {pct(b)}" for a, b in zip(t.J_rel_error_median,
                                                                              t.J_rel_error_max)],
        "speed floor share (median; the layout's best run)": [f"{pct(a)}; {pct(b)}" for a, b in
                                                              zip(t.floor_share_median, t.floor_share_layout_best)],
        "settling [s]": [fmt(x, ".2f") + (f" ({k} not settled)" if k else "") for x, k in zip(t.settling_time_s_median,
                                                                                               t.not_settled)],
        "min clearance [m] (median / min; margin)": [f"{sig(a)} / {sig(b)}; {sig(m)}" for a, b, m in
                                                     zip(t.min_clearance_m_median, t.min_clearance_m_min,
                                                         t.collision_margin_m)],
        "below margin": t.below_margin,
        "max swing [deg]": [fmt(x, ".1f") for x in t.max_swing_deg_median],
        "final error [m]": [sig(x) for x in t.final_error_m_median],
        "pruned flights (share of evaluations)": [f"{k} ({pct(s)})" for k, s in zip(t.pruned_evaluations,
                                                                                    t.pruned_share)],
        "steps in pruned flights": [pct(x) for x in t.pruned_steps_share],
        **{name: t[name] for name in FLIGHT_STATUSES},
        "failed or missing jobs": t.failed_or_missing_jobs,
    })


def show_layouts(t: pd.DataFrame) -> pd.DataFrame:
    seeds = [f"{a}" if a == b else f"{a}-{b}" for a, b in zip(t.seeds_min, t.seeds_max)]
    return pd.DataFrame({
        "layout": t.layout, "jobs": t.jobs, "variants": t.variants, "seeds per variant": seeds,
        "J* [m s^2]": [fmt(x, ".1f") for x in t.J_star],
        "J* from": ["reference" if s == "reference" else ("best run (beat the reference)" if beat else "best run")
                    for s, beat in zip(t.J_star_source, t.run_beat_reference)],
        "reference J": [fmt(x, ".1f") + (f" ({by})" if by else "") for x, by in zip(t.J_reference, t.reference_by)],
        "best run": [f"{r} ({fmt(j, '.1f')})" for r, j in zip(t.best_run, t.best_run_J)],
        "J floor [m s^2]": [fmt(x, ".1f") for x in t.J_floor],
        "floor share of the best run's J_time": [pct(x) for x in t.best_run_floor_share],
        "floor share (median of all runs)": [pct(x) for x in t.floor_share_median],
    })


def show_bounds(t: pd.DataFrame) -> pd.DataFrame:
    """One row per layout: the searched box, then per gain the share of final gains on its lower / upper bound."""
    if t.empty:
        return t
    box = lambda a, b: f"[{fmt(a, '.4g') if isinstance(a, float) else a}, {fmt(b, '.4g') if isinstance(b, float) else b}]"  # noqa: E731
    rows = []
    for lay, g in t.groupby("layout", sort=False):
        boxes: dict[str, list] = {}  # box -> the gains searched in it (tuned planner parameters have their own)
        for s, a, b, k in zip(g.space, g.lower, g.upper, g.gain):
            boxes.setdefault(f"{s} {box(a, b)}", []).append(k)
        text = "; ".join(b if len(boxes) == 1 else f"{b} ({', '.join(ks) if len(ks) < 6 else 'k_mx .. k_tz'})"
                         for b, ks in boxes.items())
        rows.append({"layout": lay, "n": int(g.n.max()), "searched box": text,
                     **{r.gain: f"{pct(r.share_at_lower)} / {pct(r.share_at_upper)}" for r in g.itertuples()}})
    return pd.DataFrame(rows)


def show_wall_times(t: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({"layout": t.layout, "variant": t.variant.map(label), "n": t.n,
                         "wall time [s] (median / total)": [f"{fmt(a, '.1f')} / {fmt(b, '.1f')}" for a, b in
                                                            zip(t.wall_time_s_median, t.wall_time_s_total)]})


def show_gains(t: pd.DataFrame) -> pd.DataFrame:
    names = [*GAINS, *(c[:-5] for c in t.columns if c.endswith("_mean") and c[:-5] not in GAINS)]  # + tuned ones
    rows = []
    for r in t.to_dict("records"):
        ours = {g: fmt(r[f"{g}_mean"], ".4f") + (f" ± {r[f'{g}_std']:.4f}" if math.isfinite(r[f"{g}_std"]) else "")
                for g in names}
        rows.append({"layout": r["layout"], "variant": label(r["variant"]),
                     "source": f"ours (mean ± std, n = {r['n']})", **ours})
        if r["variant"] in PAPER_GAINS:
            rows.append({"layout": r["layout"], "variant": LABEL[r["variant"]], "source": "paper §IV",
                         **{g: f"{r[f'{g}_paper']:.4f}" for g in GAINS}, **{g: "–" for g in names[len(GAINS):]}})
    return pd.DataFrame(rows)


def show_stats(t: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "scope": t.family, "value": t.value, "a vs b": [f"{label(a)} vs {label(b)}" for a, b in zip(t.a, t.b)],
        "pairs": t.n, "median a": [fmt(x, ".4g") for x in t.median_a], "median b": [fmt(x, ".4g") for x in t.median_b],
        "median(a - b)": [fmt(x, ".4g") for x in t.median_diff],
        "numerical error": [fmt(x, ".3g") for x in t.numerical_error],
        "a lower": [f"{k}/{n}" for k, n in zip(t.a_lower, t.n)],
        "W": [fmt(x, ".1f") for x in t.statistic], "test": t.method,
        "p": [fmt(x, ".3g") if ok else note for x, ok, note in zip(t.p, t.tested, t.note)],
        "p (Holm)": [fmt(x, ".3g") if ok else note for x, ok, note in zip(t.p_holm, t.tested, t.note)],
        "r (rank-biserial)": [fmt(x, "+.2f") for x in t.effect],
        "can reach significance": ["yes" if ok else "no" for ok in t.can_reach], "verdict": t.verdict,
    })
