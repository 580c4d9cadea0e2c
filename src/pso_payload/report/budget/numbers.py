"""Budget study, the numbers: jobs (collect.py) -> best J per (layout, variant, seed, budget) -> success rates.

Definitions (best J at a budget, prefixes of longer jobs, success, Wilson intervals): budget/build.py.

**Delivery** at a budget B: the share of runs whose final flight is delivered (status ``reached``, counted with
the 1 ms status where recorded: collect.counted_status), over the values that *have* a flight at B: those of a job
of budget B itself. A prefix of a longer job has no flight at B (its best gains after B evaluations were never
re-flown), so it counts in the success rate, not in the delivery rate; ``n_status`` says how many do.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ...optim.registry import REGISTRY
from ...pipeline.jobdir import SUMMARY
from ..core.best_known import best_known as ref_best_known
from ..core.best_known import read_best_known
from ..core.jobs import job_summary
from ..core.settings import settings
from ..core.stats import wilson
from ..core.style import layouts_of, variants_of
from ..core.tables import rate_pct

PAPER_BUDGET = 5000
TOLERANCE = 1e-3  # success: J <= J* + 0.1 % |J*|
TARGETS = (0.5, 0.9)


def best_at_budgets(jobs: list[dict], budgets, not_used: list[dict] | None = None) -> pd.DataFrame:
    """One row per (layout, variant, seed, evaluations) of the study: the best J after that many evaluations."""
    rows = {}
    for j in sorted(jobs, key=lambda j: j["path"]):
        own = j["particles"] * j["iterations"]
        prefix = REGISTRY[j["variant"]].budget_prefix if j["variant"] in REGISTRY else False
        for b in budgets:
            if b == own:
                value, source, rank, status = j["gbest"][-1], "own job", 0, j.get("status")
            elif prefix and b < own and b % j["particles"] == 0:
                k = min(b // j["particles"], len(j["gbest"])) - 1  # a run that stopped early keeps its best
                value, source, rank, status = j["gbest"][k], f"prefix of a {own}-evaluation job", 1, None
            else:
                continue
            key = (j["layout"], j["variant"], j["seed"], b)
            if key in rows and rows[key]["rank"] <= rank:
                if rows[key]["rank"] == rank and not_used is not None:
                    not_used.append({"layout": j["layout"], "variant": j["variant"], "seed": j["seed"],
                                     "particles": j["particles"], "iterations": j["iterations"], "path": j["path"],
                                     "reason": f"duplicate for {b} evaluations (used {rows[key]['path']})"})
                continue
            rows[key] = {"layout": j["layout"], "variant": j["variant"], "seed": j["seed"], "evaluations": b,
                         "J": float(value), "source": source, "rank": rank, "path": j["path"], "status": status,
                         "calls_made": len(j["gbest"]), "calls_budget": j["iterations"]}
    df = pd.DataFrame(list(rows.values()))
    return df.drop(columns="rank") if len(df) else df


def best_known(df: pd.DataFrame, path: str | None) -> tuple[dict[str, float], str]:
    """J* per layout and where it comes from, in words (core.best_known, as in the paper report).

    A reference optimum is a best *known* J: when a run of the study is below it, that run's J is J*. A layout
    the file has no entry for, or whose reference job solved another problem (other settings than this study's
    jobs, where the file or the job directories let that be checked), takes the best J of any run of the study."""
    if not path:
        return {lay: float(g["J"].min()) for lay, g in df.groupby("layout")}, "the best J of any run in this study"
    reference = read_best_known(path)
    runs = df.rename(columns={"J": "objective"}).assign(
        variant=df["variant"] if "variant" in df else "run", seed=df["seed"] if "seed" in df else 0)
    ours = {}
    for lay, g in df.groupby("layout"):
        d = Path(str(g["path"].iloc[0])) if "path" in g and str(g["path"].iloc[0]) else None
        if d is not None and (d / SUMMARY).is_file():
            ours[lay] = settings(d, job_summary(d))
    best = ref_best_known(runs, reference, path, ours)
    jstar = {lay: best[lay].J_star for lay in sorted(best)}
    return jstar, "; ".join(f"`{lay}`: {best[lay].sentence(path)}" for lay in sorted(best))


def summarise(df: pd.DataFrame, jstar: dict[str, float], tolerance: float = TOLERANCE) -> pd.DataFrame:
    """Per (layout, variant, evaluations): n, median/IQR of J, successes, rate and its Wilson interval."""
    rows = []
    for lay in layouts_of(df):
        for var in variants_of(df[df.layout == lay]):
            sub = df[(df.layout == lay) & (df.variant == var)]
            for b, g in sorted(sub.groupby("evaluations"), key=lambda t: t[0]):
                J = g["J"].to_numpy(float)
                ok = J <= jstar[lay] + tolerance * abs(jstar[lay])
                lo, hi = wilson(int(ok.sum()), len(J))
                st = g["status"].dropna().astype(str) if "status" in g else pd.Series([], dtype=str)
                dk, dn = int((st == "reached").sum()), len(st)
                dlo, dhi = wilson(dk, dn)
                rows.append({"layout": lay, "variant": var, "evaluations": int(b), "n": len(J),
                             "J_median": float(np.median(J)), "J_q25": float(np.percentile(J, 25)),
                             "J_q75": float(np.percentile(J, 75)), "J_best": float(J.min()), "J_star": jstar[lay],
                             "successes": int(ok.sum()), "success_rate": float(ok.mean()), "wilson_low": lo,
                             "wilson_high": hi, "delivered": dk, "n_status": dn,
                             "delivery_rate": dk / dn if dn else math.nan, "delivery_low": dlo, "delivery_high": dhi,
                             "stopped_early": int((g["calls_made"] < g["calls_budget"]).sum()),
                             "from_prefix": int((g["source"] != "own job").sum())})
    return pd.DataFrame(rows)


def evaluations_needed(res: pd.DataFrame, targets=TARGETS) -> pd.DataFrame:
    """Smallest study budget at which each (layout, variant) reaches each target success rate (NaN: none).

    ``not_run_below_<t>``: the study budgets below that one at which the variant has no run (comma-
    separated; empty if none); where there are any, the budget found is only an upper bound."""
    study = sorted(set(res["evaluations"]))
    rows = []
    for (lay, var), g in res.groupby(["layout", "variant"], sort=False):
        g = g.sort_values("evaluations")
        ran = set(g.evaluations)
        row = {"layout": lay, "variant": var}
        for t in targets:
            hit = g[g.success_rate >= t]
            first = float(hit["evaluations"].iloc[0]) if len(hit) else math.nan
            row[f"evaluations_for_{t:g}"] = first
            row[f"not_run_below_{t:g}"] = ",".join(str(b) for b in study if b < first and b not in ran)
        row["max_evaluations"] = int(g["evaluations"].max())
        rows.append(row)
    return pd.DataFrame(rows)


def delivery(r) -> str:
    """``k/n = p % [low, high]`` of a row's delivery, or why it is not known."""
    if not r.n_status:
        return "not known (no flight at this budget: prefixes only)"
    return f"{r.delivered}/{r.n_status} = {rate_pct(r.delivery_rate)} % [{rate_pct(r.delivery_low)}, " \
           f"{rate_pct(r.delivery_high)}]"


def interval(r) -> str:
    """``k/n = p % [low, high]`` of a row with successes, n, success_rate, wilson_low, wilson_high."""
    return f"{r.successes}/{r.n} = {rate_pct(r.success_rate)} % [{rate_pct(r.wilson_low)}, {rate_pct(r.wilson_high)}]"
