"""Generalisation report, the numbers: held-out statistics per tuning mode and paired comparisons.

**Table** (:func:`summary_table`), one row per layout family x variant x tuning mode: the held-out
flights of all its seeds pooled (n = seeds x M), median and IQR of J, collision probability and
success rate (status ``reached``) with 95 % Wilson intervals from ``pipeline.evaluate.statistics``
/ ``wilson``, the per-seed spread (min-max over seeds) of the collision probability and of the
median J, the median min clearance, and the training numbers (median over seeds of the training
objective and of the median training J). The references (hand-set and the paper's SAPSO gains)
appear once per family and held-out setting: they fly the same scenarios for every job, so the
flights of one job are taken (:func:`reference_rows`).

**Paired comparisons** (:func:`comparisons`): a robust mode (K > 1) against the per-scenario mode
(K = 1) of the same variant, on pairs (seed, held-out scenario): both modes' gains of one seed
fly the same M scenarios, so the comparison is per scenario, pooled over the seeds present in
both modes whose held-out scenarios are the same (collect.same_scenarios).

* collision: McNemar's exact test, i.e. the two-sided binomial test of b against b + c with
  p = 1/2 (``scipy.stats.binomtest``), b = pairs where only the robust gains collide, c = pairs
  where only the per-scenario gains do; with d = b + c discordant pairs the smallest possible p is
  2 / 2^d, so below d = 6 no outcome can reach p < 0.05: the verdict says so;
* held-out J: the Wilcoxon signed-rank test of robust - per-scenario (core.stats.paired_test,
  which reports no p below 6 non-zero pairs);

Holm's correction runs over every test of one layout family (both tests, every variant and mode
pair). Significance level :data:`ALPHA`.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pandas as pd

from ...pipeline.evaluate import statistics
from ..core.stats import holm, mcnemar_exact, min_p, paired_test
from ..core.style import layouts_of, variant_rank
from .collect import REFERENCE_LABEL, REFERENCES, Evaluated, heldout_key, mode_name, same_scenarios

ALPHA = 0.05


def _stat_row(J, status, clearance) -> dict:
    st = statistics(np.asarray(J, float), np.asarray(status).astype(str), np.asarray(clearance, float))
    lo, hi = st["collision_ci95"]
    slo, shi = st["success_ci95"]
    return {"flights": st["n"], "J_median": st["J_median"], "J_q25": st["J_q25"], "J_q75": st["J_q75"],
            "collisions": st["statuses"].get("collision", 0), "collision_probability": st["collision_probability"],
            "collision_low": lo, "collision_high": hi, "successes": st["statuses"].get("reached", 0),
            "success_rate": st["success_rate"], "success_low": slo, "success_high": shi,
            "min_clearance_m_median": st.get("min_clearance_m_median", math.nan)}


def _order(jobs: list[Evaluated]) -> list[tuple[str, str, int]]:
    keys = {(j.layout, j.variant, j.K) for j in jobs}
    lay_rank = {lay: i for i, lay in enumerate(layouts_of(pd.DataFrame({"layout": [k[0] for k in keys]})))}
    return sorted(keys, key=lambda k: (lay_rank[k[0]], variant_rank(k[1]), k[1], k[2]))


def reference_rows(jobs: list[Evaluated]) -> list[tuple[str, str, Evaluated]]:
    """(layout, held-out key, the first job) for every distinct held-out setting of every family."""
    seen, out = set(), []
    for j in sorted(jobs, key=lambda j: (j.layout, str(j.dir))):
        key = (j.layout, heldout_key(j.evaluation))
        if key not in seen:
            seen.add(key)
            out.append((j.layout, key[1], j))
    return out


def summary_table(jobs: list[Evaluated]) -> pd.DataFrame:
    """One row per (layout, variant, K) and per reference and family (module docstring)."""
    rows = []
    refs = reference_rows(jobs)
    settings = {}  # layout -> number of distinct held-out settings (a label only if > 1)
    for lay, _, _ in refs:
        settings[lay] = settings.get(lay, 0) + 1
    for lay in dict.fromkeys(k[0] for k in _order(jobs)):
        for _, var, K in [k for k in _order(jobs) if k[0] == lay]:
            group = [j for j in jobs if (j.layout, j.variant, j.K) == (lay, var, K)]
            t = pd.concat([j.rows("tuned") for j in group], ignore_index=True)
            per_seed_p = [float(np.mean(j.rows("tuned").status == "collision")) for j in group]
            per_seed_J = [float(np.median(j.rows("tuned").J)) for j in group]
            rows.append({"layout": lay, "variant": var, "K": K, "mode": mode_name(K), "jobs": len(group),
                         "seeds": ",".join(str(j.seed) for j in sorted(group, key=lambda j: j.seed)),
                         "train_objective_median": float(np.median([float(j.summary["objective"]) for j in group])),
                         "train_J_median": float(np.median([np.median(j.train_J) for j in group])),
                         **_stat_row(t.J, t.status, t.min_clearance_m),
                         "seed_collision_min": min(per_seed_p), "seed_collision_max": max(per_seed_p),
                         "seed_J_median_min": min(per_seed_J), "seed_J_median_max": max(per_seed_J),
                         "heldout_settings": len({heldout_key(j.evaluation) for j in group})})
        n = 0
        for rlay, _, j in refs:
            if rlay != lay:
                continue
            n += 1
            for who in REFERENCES:
                r = j.rows(who)
                rows.append({"layout": lay, "variant": REFERENCE_LABEL[who], "K": 0,
                             "mode": "reference" + (f" (held-out setting {n})" if settings[lay] > 1 else ""),
                             "jobs": 0, "seeds": "", "train_objective_median": math.nan, "train_J_median": math.nan,
                             **_stat_row(r.J, r.status, r.min_clearance_m), "seed_collision_min": math.nan,
                             "seed_collision_max": math.nan, "seed_J_median_min": math.nan,
                             "seed_J_median_max": math.nan, "heldout_settings": 1})
    return pd.DataFrame(rows)


def pairs(robust: list[Evaluated], single: list[Evaluated]) -> tuple[pd.DataFrame, list[str]]:
    """Tuned flights of two modes paired on (seed, scenario_seed), and notes on seeds that could not be paired."""
    by_seed = {j.seed: j for j in single}
    parts, notes = [], []
    for a in sorted(robust, key=lambda j: j.seed):
        b = by_seed.get(a.seed)
        if b is None:
            notes.append(f"seed {a.seed}: no {mode_name(single[0].K) if single else 'per-scenario'} job")
            continue
        if not same_scenarios(a, b):
            notes.append(f"seed {a.seed}: the two jobs' held-out scenarios differ (settings or reference flights)")
            continue
        m = a.rows("tuned").merge(b.rows("tuned"), on="scenario_seed", suffixes=("_a", "_b"), validate="one_to_one")
        m.insert(0, "seed", a.seed)
        parts.append(m)
    for b in single:
        if b.seed not in {a.seed for a in robust}:
            notes.append(f"seed {b.seed}: no {mode_name(robust[0].K) if robust else 'robust'} job")
    cols = ["seed", "scenario_seed", "J_a", "J_b", "status_a", "status_b"]
    return (pd.concat(parts, ignore_index=True)[cols] if parts else pd.DataFrame(columns=cols)), notes


def comparisons(jobs: list[Evaluated], alpha: float = ALPHA) -> pd.DataFrame:
    """Paired tests of every robust mode against a smaller-K mode per layout and variant (module docstring)."""
    rows = []
    for lay, var in dict.fromkeys((k[0], k[1]) for k in _order(jobs)):
        ks = sorted({j.K for j in jobs if (j.layout, j.variant) == (lay, var)})
        for kb, ka in combinations(ks, 2):  # ka > kb: a = the larger K
            ga = [j for j in jobs if (j.layout, j.variant, j.K) == (lay, var, ka)]
            gb = [j for j in jobs if (j.layout, j.variant, j.K) == (lay, var, kb)]
            p, notes = pairs(ga, gb)
            common = {"layout": lay, "variant": var, "K_a": ka, "K_b": kb, "a": mode_name(ka), "b": mode_name(kb),
                      "pairs": len(p), "seeds": len(set(p.seed)), "notes": "; ".join(notes)}
            ca, cb = (p.status_a == "collision").to_numpy(), (p.status_b == "collision").to_numpy()
            b_only, c_only = int(np.sum(ca & ~cb)), int(np.sum(~ca & cb))
            pv, pmin = mcnemar_exact(b_only, c_only)
            rows.append({**common, "test": "McNemar exact (collision)", "value_a": float(ca.mean()) if len(p) else
                         math.nan, "value_b": float(cb.mean()) if len(p) else math.nan, "only_a": b_only,
                         "only_b": c_only, "discordant": b_only + c_only, "statistic": float(b_only), "p": pv,
                         "p_min_possible": pmin, "can_reach": pmin < alpha and len(p) > 0,
                         "effect": (b_only - c_only) / (b_only + c_only) if b_only + c_only else 0.0})
            if len(p):
                t = paired_test(p.J_a.to_numpy(float), p.J_b.to_numpy(float))
                pmin_w = min_p(t.n_nonzero)
                rows.append({**common, "test": "Wilcoxon signed-rank (held-out J)", "value_a": t.median_a,
                             "value_b": t.median_b, "only_a": t.a_lower, "only_b": int(np.sum(p.J_a > p.J_b)),
                             "discordant": t.n_nonzero, "statistic": t.statistic, "p": t.p if t.tested else math.nan,
                             "p_min_possible": pmin_w, "can_reach": t.tested and pmin_w < alpha, "effect": t.effect,
                             "median_diff": t.median_diff})
            else:
                rows.append({**common, "test": "Wilcoxon signed-rank (held-out J)", "value_a": math.nan,
                             "value_b": math.nan, "only_a": 0, "only_b": 0, "discordant": 0, "statistic": math.nan,
                             "p": math.nan, "p_min_possible": 1.0, "can_reach": False, "effect": math.nan})
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    if "median_diff" not in out:
        out["median_diff"] = math.nan
    out["p_holm"] = math.nan
    for lay in out.layout.unique():
        sel = out.layout == lay
        out.loc[sel, "p_holm"] = holm(out.loc[sel, "p"].to_numpy(float))
    out["significant"] = out.p_holm < alpha
    out["verdict"] = [verdict(r, alpha) for r in out.itertuples()]
    return out


def verdict(r, alpha: float = ALPHA) -> str:
    """Plain words for one test row: who is lower, significant or within noise, or why it cannot tell."""
    mc = r.test.startswith("McNemar")
    what = "collides less" if mc else "has lower held-out J"
    if r.pairs == 0:
        return "not tested: no pairs (" + (r.notes or "no common seed") + ")"
    if r.discordant == 0:
        return ("no difference: both modes collide in exactly the same scenarios (no discordant pair)" if mc else
                "no difference: identical held-out J in every pair")
    side = r.a if r.effect < 0 else r.b
    seen = f"{side} {what} in these data" if r.effect != 0 else "no direction in these data"
    if not mc and not math.isfinite(r.p):
        return (f"within noise: {seen}, but only {r.discordant} pairs differ (the signed-rank test needs at least 6 "
                f"to reach p < {alpha:g}; not tested)")
    if not r.can_reach:
        return (f"within noise: {seen}, but with {r.discordant} discordant pair(s) no outcome could reach "
                f"p < {alpha:g} (smallest possible p = {r.p_min_possible:.3g})")
    if r.effect != 0 and r.p_holm < alpha:
        return f"{side} {what} (significant, Holm p = {r.p_holm:.3g})"
    return f"within noise: {seen}, Holm p = {r.p_holm:.3g}"
