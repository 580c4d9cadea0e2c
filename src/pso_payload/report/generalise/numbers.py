"""Generalisation report, the numbers: the seed is the unit of every test; pooled flights are description.

A tuning seed is one draw of the tuning procedure (its optimiser run and, for K > 1, its K training scenarios);
the M held-out scenarios are the same fixed set for every job of a family. So the M flights of one seed are not M
independent draws of the tuning: a test that counts them as such (the former McNemar and Wilcoxon over seeds x
scenarios) is about the few gain vectors at hand, not the procedure. Here:

**Per seed** (:func:`seed_table`): each job's held-out **delivery rate** (share of its M flights delivered:
status ``reached``, counted with the 1 ms status where present, core.heldout.status_used) and **collision rate**, and
the hand-set gains' rates on the same job's scenarios.

**Tests** (:func:`seed_tests`), per layout family and variant, on the per-seed rates: each pair of tuning modes
(a = the larger K, paired by seed: the same optimiser seed, held-out scenarios checked identical by
collect.same_scenarios; the K training draws differ between modes, so this pairing matches independent runs
and the test stays valid), and each mode against the hand-set gains (paired with the hand-set rate on the
same scenarios). Two-sided Wilcoxon signed-rank test of the per-seed differences a - b on the non-zero ones
(core.stats.paired_test: exact, or scipy's exact permutation test when |d| ties, n <= 13; the ``method``
column says which; below 6 non-zero seeds no p), Holm over every test of one family (:data:`ALPHA`), and
whether each can reach significance under Holm (core.stats.holm_steps / power_note).

**Description** (:func:`summary_table`, :func:`pooled`): the flights of all seeds pooled (n = seeds x M) with
95 % Wilson intervals (core.stats.wilson), median and IQR of J, the per-seed median and range of the rates,
the references once per family and held-out setting (:func:`reference_rows`); and, per mode pair, the
scenario-level counts (pairs where only one mode collides or delivers), without a p-value.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pandas as pd

from ..core.stats import holm, holm_steps, min_p, paired_test, power_note, wilson
from ..core.style import layouts_of, variant_rank
from .collect import COLLISION, DELIVERED, REFERENCE_LABEL, REFERENCES, Evaluated, heldout_key, mode_name, \
    same_scenarios

ALPHA = 0.05
ROBUST_TARGET = (0.80, 0.05)  # issue 19: robust tuning delivers in >= 80 % of the held-out scenarios, collides <= 5 %
MEASURES = {"delivery": DELIVERED, "collision": COLLISION}  # measure -> the status it counts
HAND_SET = "hand_set"
HAND_LABEL = REFERENCE_LABEL[HAND_SET]


def rate_row(J, status, clearance) -> dict:
    """Pooled description of some flights: n, J median/IQR, delivered and collisions with 95 % Wilson intervals."""
    J, status = np.asarray(J, float), np.asarray(status).astype(str)
    n = int(J.size)
    out = {"flights": n}
    q25, q50, q75 = np.percentile(J, [25, 50, 75]) if n else (math.nan,) * 3
    out.update(J_median=float(q50), J_q25=float(q25), J_q75=float(q75))
    for measure, st in MEASURES.items():
        k = int(np.sum(status == st))
        lo, hi = wilson(k, n)
        word = "delivered" if measure == "delivery" else "collisions"
        out.update({word: k, f"{measure}_rate": k / n if n else math.nan, f"{measure}_low": lo,
                    f"{measure}_high": hi})
    clearance = np.asarray(clearance, float)
    out["min_clearance_m_median"] = float(np.median(clearance)) if clearance.size else math.nan
    return out


def _rates(j: Evaluated, who: str = "tuned") -> dict[str, float]:
    st = j.rows(who).status_used.to_numpy(str)
    return {m: float(np.mean(st == s)) if st.size else math.nan for m, s in MEASURES.items()}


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


def delivery_time(j: Evaluated, who: str = "tuned") -> float:
    """Median settling time [s] of one gain vector's delivered held-out flights (the 10 ms flight's settling time,
    finite only where it settled); NaN where none was delivered or the evaluation has no settling times."""
    r = j.rows(who)
    if "settling_time_s" not in r.columns:
        return math.nan
    t = r.settling_time_s.to_numpy(float)[(r.status_used.to_numpy(str) == DELIVERED)]
    t = t[np.isfinite(t)]
    return float(np.median(t)) if t.size else math.nan


def target_rows(seeds: pd.DataFrame, tests: pd.DataFrame) -> pd.DataFrame:
    """Issue 19's target for robust tuning, per family, variant and robust mode (K > 1): the per-seed median
    delivery rate >= 80 % and collision rate <= 5 % (:data:`ROBUST_TARGET`; a seed is one tuning, flown on all M
    held-out scenarios), and delivery significantly higher than per-scenario tuning and than the hand-set gains in
    the per-seed tests (:func:`seed_tests`, Holm). ``met``: all four; ``seeds_meeting``: seeds within both rates."""
    rows = []
    for (lay, var, K), g in seeds[seeds.K > 1].groupby(["layout", "variant", "K"], sort=False):
        d, c = float(np.median(g.delivery_rate)), float(np.median(g.collision_rate))
        row = {"layout": lay, "variant": var, "K": int(K), "mode": mode_name(K), "seeds": len(g),
               "delivery_median": d, "collision_median": c,
               "seeds_meeting": int(np.sum((g.delivery_rate >= ROBUST_TARGET[0]) & (g.collision_rate <= ROBUST_TARGET[1]))),
               "delivery_ok": d >= ROBUST_TARGET[0], "collision_ok": c <= ROBUST_TARGET[1]}
        for name, k_b in (("vs_per_scenario", 1), ("vs_hand_set", 0)):  # seed_tests: K_b = 0 is the hand-set gains
            t = tests[(tests.layout == lay) & (tests.variant == var) & (tests.K_a == K) & (tests.K_b == k_b)
                      & (tests.measure == "delivery")] if not tests.empty else tests
            row[name] = str(t.direction.iloc[0]) if len(t) else "not tested"
        row["met"] = bool(row["delivery_ok"] and row["collision_ok"] and row["vs_per_scenario"] == "better"
                          and row["vs_hand_set"] == "better")
        rows.append(row)
    return pd.DataFrame(rows)


def seed_table(jobs: list[Evaluated]) -> pd.DataFrame:
    """One row per job (= tuning seed): its held-out delivery and collision rates, median J, the hand-set rates."""
    rows = []
    for lay, var, K in _order(jobs):
        for j in sorted((j for j in jobs if (j.layout, j.variant, j.K) == (lay, var, K)), key=lambda j: j.seed):
            r, h = _rates(j), _rates(j, HAND_SET)
            rows.append({"layout": lay, "variant": var, "K": K, "mode": mode_name(K), "seed": j.seed,
                         "held_out": len(j.rows("tuned")), "delivery_rate": r["delivery"],
                         "collision_rate": r["collision"], "J_median": float(np.median(j.rows("tuned").J)),
                         "delivery_time_median_s": delivery_time(j),
                         "hand_set_delivery_rate": h["delivery"], "hand_set_collision_rate": h["collision"],
                         "hand_set_delivery_time_median_s": delivery_time(j, HAND_SET),
                         "train_objective": float(j.summary["objective"]), "train_flights": K,
                         "train_delivered": train_delivered(j)})
    return pd.DataFrame(rows)


def train_delivered(j: Evaluated) -> int:
    """How many of a job's K training flights (its best gains) delivered: status ``reached`` at dt = 1 ms where the
    job re-flew them (``train_status_fine_step``; K = 1: ``status_fine_step``), else the 10 ms status."""
    s = j.summary
    if j.K > 1:
        status = s.get("train_status_fine_step") or s.get("train_status") or []
    else:
        status = [s.get("status_fine_step") or s.get("status")]
    return int(sum(str(x) == DELIVERED for x in status))


def training_rows(seeds: pd.DataFrame) -> pd.DataFrame:
    """Per family, variant and robust mode (K > 1): the seeds whose best gains delivered on all K training scenarios
    (``all``), on none (``none``) and on some; the median training objective and the per-seed median held-out rates
    of the ``all`` and ``none`` groups (NaN where a group is empty). Where ``none`` seeds have a higher objective
    than ``all`` seeds, the optimiser stopped short of gains it could have found (the objective prefers arriving)."""
    rows = []
    for (lay, var, K), g in seeds[seeds.K > 1].groupby(["layout", "variant", "K"], sort=False):
        row = {"layout": lay, "variant": var, "K": int(K), "mode": mode_name(K), "seeds": len(g),
               "some": int(((g.train_delivered > 0) & (g.train_delivered < K)).sum())}
        for name, sel in (("all", g.train_delivered == K), ("none", g.train_delivered == 0)):
            h = g[sel]
            row.update({name: len(h), f"{name}_objective_median": float(h.train_objective.median()) if len(h) else math.nan,
                        **{f"{name}_{m}_median": float(h[f"{m}_rate"].median()) if len(h) else math.nan
                           for m in MEASURES}})
        rows.append(row)
    return pd.DataFrame(rows)


def summary_table(jobs: list[Evaluated]) -> pd.DataFrame:
    """One row per (layout, variant, K) and per reference and family: pooled flights (description) and per-seed
    median and range of the rates (module docstring)."""
    rows = []
    refs = reference_rows(jobs)
    settings: dict[str, int] = {}  # layout -> number of distinct held-out settings (a label only if > 1)
    for lay, _, _ in refs:
        settings[lay] = settings.get(lay, 0) + 1
    for lay in dict.fromkeys(k[0] for k in _order(jobs)):
        for _, var, K in [k for k in _order(jobs) if k[0] == lay]:
            group = sorted((j for j in jobs if (j.layout, j.variant, j.K) == (lay, var, K)), key=lambda j: j.seed)
            t = pd.concat([j.rows("tuned") for j in group], ignore_index=True)
            per = [_rates(j) for j in group]
            spread = {f"seed_{m}_{name}": float(f([p[m] for p in per])) for m in MEASURES
                      for name, f in (("median", np.median), ("min", np.min), ("max", np.max))}
            rows.append({"layout": lay, "variant": var, "K": K, "mode": mode_name(K), "jobs": len(group),
                         "seeds": ",".join(str(j.seed) for j in group),
                         "train_objective_median": float(np.median([float(j.summary["objective"]) for j in group])),
                         "train_J_median": float(np.median([np.median(j.train_J) for j in group])),
                         **rate_row(t.J, t.status_used, t.min_clearance_m), **spread,
                         "seed_J_median_min": min(float(np.median(j.rows("tuned").J)) for j in group),
                         "seed_J_median_max": max(float(np.median(j.rows("tuned").J)) for j in group),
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
                             **rate_row(r.J, r.status_used, r.min_clearance_m)})
    return pd.DataFrame(rows)


def pairs(robust: list[Evaluated], single: list[Evaluated]) -> tuple[list[tuple[Evaluated, Evaluated]], list[str]]:
    """Jobs of two modes paired by seed (held-out scenarios identical), and notes on seeds that could not be."""
    by_seed = {j.seed: j for j in single}
    out, notes = [], []
    for a in sorted(robust, key=lambda j: j.seed):
        b = by_seed.get(a.seed)
        if b is None:
            notes.append(f"seed {a.seed}: no {mode_name(single[0].K) if single else 'per-scenario'} job")
        elif not same_scenarios(a, b):
            notes.append(f"seed {a.seed}: the two jobs' held-out scenarios differ (settings or reference flights)")
        else:
            out.append((a, b))
    for b in single:
        if b.seed not in {a.seed for a in robust}:
            notes.append(f"seed {b.seed}: no {mode_name(robust[0].K) if robust else 'robust'} job")
    return out, notes


def _test_row(common: dict, measure: str, a, b) -> dict:
    t = paired_test(np.asarray(a, float), np.asarray(b, float))
    d = np.asarray(a, float) - np.asarray(b, float)
    return {**common, "measure": measure, "median_a": t.median_a, "median_b": t.median_b,
            "mean_a": float(np.mean(a)) if len(a) else math.nan, "mean_b": float(np.mean(b)) if len(b) else math.nan,
            "a_higher": int(np.sum(d > 0)), "a_lower": int(np.sum(d < 0)), "ties": int(np.sum(d == 0)),
            "n_nonzero": t.n_nonzero, "statistic": t.statistic, "p": t.p, "method": t.method or t.note,
            "effect": t.effect, "tested": t.tested}


def seed_tests(jobs: list[Evaluated], alpha: float = ALPHA) -> pd.DataFrame:
    """Per-seed tests of every mode pair and of every mode against the hand-set gains (module docstring)."""
    rows = []
    for lay, var in dict.fromkeys((k[0], k[1]) for k in _order(jobs)):
        by_k = {K: [j for j in jobs if (j.layout, j.variant, j.K) == (lay, var, K)]
                for K in sorted({j.K for j in jobs if (j.layout, j.variant) == (lay, var)})}
        base = {"layout": lay, "variant": var}
        for kb, ka in combinations(by_k, 2):  # ka > kb: a = the larger K
            matched, notes = pairs(by_k[ka], by_k[kb])
            common = {**base, "a": mode_name(ka), "b": mode_name(kb), "K_a": ka, "K_b": kb, "seeds": len(matched),
                      "notes": "; ".join(notes)}
            for m in MEASURES:
                rows.append(_test_row(common, m, [_rates(x)[m] for x, _ in matched], [_rates(y)[m] for _, y in matched]))
        for K in sorted(by_k, reverse=True):
            group = sorted(by_k[K], key=lambda j: j.seed)
            common = {**base, "a": mode_name(K), "b": HAND_LABEL, "K_a": K, "K_b": 0, "seeds": len(group), "notes": ""}
            for m in MEASURES:
                rows.append(_test_row(common, m, [_rates(j)[m] for j in group], [_rates(j, HAND_SET)[m] for j in group]))
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    out["p_holm"], out["can_reach"], out["power_note"] = math.nan, False, ""
    for lay in out.layout.unique():
        sel = out.index[out.layout == lay]
        out.loc[sel, "p_holm"] = holm(out.loc[sel, "p"].to_numpy(float))
        tested = [i for i in sel if out.at[i, "tested"]]
        steps = dict(zip(tested, holm_steps([min_p(out.at[i, "n_nonzero"]) for i in tested], alpha)))
        for i in sel:
            if int(out.at[i, "n_nonzero"]) == 0:  # the same rate on every seed: no difference, no power to discuss
                continue
            ok, note = power_note(int(out.at[i, "n_nonzero"]), steps.get(i, 1), len(tested), alpha)
            out.at[i, "can_reach"], out.at[i, "power_note"] = ok, note
    out["family_tests"] = out.groupby("layout").tested.transform("sum").astype(int)
    out["significant"] = out.p_holm < alpha
    out["direction"] = [direction(r) for r in out.itertuples()]
    out["verdict"] = [verdict(r) for r in out.itertuples()]
    return out


def direction(r) -> str:
    """better / worse / not separated: a against b (delivery: higher is better; collision: lower is)."""
    if not (r.significant and r.effect != 0):
        return "not separated"
    higher = r.effect > 0
    return "better" if higher == (r.measure == "delivery") else "worse"


def what(measure: str, higher: bool) -> str:
    if measure == "delivery":
        return "delivers more" if higher else "delivers less"
    return "collides more" if higher else "collides less"


def verdict(r) -> str:
    """Plain words for one per-seed test row."""
    if r.seeds == 0:
        return "not tested: no seed in both (" + (r.notes or "no common seed") + ")"
    if r.n_nonzero == 0:
        return f"no difference: the same rate on every one of {r.seeds} seeds"
    seen = f"{r.a} {what(r.measure, r.effect > 0)} in these data" if r.effect != 0 else "no direction in these data"
    if not r.tested:
        return f"not tested: only {r.n_nonzero} of {r.seeds} seeds differ (6 needed); {seen}"
    if r.significant and r.effect != 0:
        return f"{r.a} {what(r.measure, r.effect > 0)} than {r.b} (significant, Holm p = {r.p_holm:.3g})"
    return f"not separated: {seen}, Holm p = {r.p_holm:.3g}" + ("" if r.can_reach else "; " + r.power_note)


def pooled(jobs: list[Evaluated]) -> pd.DataFrame:
    """Scenario-level description per mode pair (no p: the M flights of a seed are not independent draws)."""
    rows = []
    for lay, var in dict.fromkeys((k[0], k[1]) for k in _order(jobs)):
        ks = sorted({j.K for j in jobs if (j.layout, j.variant) == (lay, var)})
        for kb, ka in combinations(ks, 2):
            matched, notes = pairs(*[[j for j in jobs if (j.layout, j.variant, j.K) == (lay, var, k)] for k in (ka, kb)])
            row = {"layout": lay, "variant": var, "a": mode_name(ka), "b": mode_name(kb), "K_a": ka, "K_b": kb,
                   "seeds": len(matched), "pairs": 0, "notes": "; ".join(notes)}
            for m, st in MEASURES.items():
                row[f"{m}_only_a"] = row[f"{m}_only_b"] = 0
            diffs = []
            for a, b in matched:
                x = a.rows("tuned").merge(b.rows("tuned"), on="scenario_seed", suffixes=("_a", "_b"),
                                          validate="one_to_one")
                row["pairs"] += len(x)
                for m, st in MEASURES.items():
                    sa, sb = x.status_used_a.to_numpy(str) == st, x.status_used_b.to_numpy(str) == st
                    row[f"{m}_only_a"] += int(np.sum(sa & ~sb))
                    row[f"{m}_only_b"] += int(np.sum(~sa & sb))
                diffs.append((x.J_a - x.J_b).to_numpy(float))
            d = np.concatenate(diffs) if diffs else np.array([])
            row["J_a_lower"], row["J_median_diff"] = int(np.sum(d < 0)), float(np.median(d)) if d.size else math.nan
            rows.append(row)
    return pd.DataFrame(rows)
