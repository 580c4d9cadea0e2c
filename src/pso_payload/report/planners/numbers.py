"""Planners report, numbers: per family and planner the held-out delivery rate, collision probability, swing
failures (95 % Wilson intervals, core/stats.py) and delivery time; each planner against the paper's leader on
the same (seed, scenario) pairs: McNemar's exact test on delivery (description of these gain vectors: the
M flights of a seed share its gains), Holm over the tests of one family; a planner with tuned parameters
(``cbf_tuned``) also gets their median over its seeds (``<name>_median``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..core.stats import holm, mcnemar_exact, wilson
from .collect import ORDER, TUNED

DELIVERED, COLLISION, SWING = "reached", "collision", "swing"
OTHER = (("timeouts", "timeout"), ("stuck", "stuck"), ("diverged", "diverged"))  # the other outcomes, counted apart


def order(planners) -> list[str]:
    """The planners in the ablation's order (unknown combinations after it, sorted)."""
    known = [p for p in ORDER if p in set(planners)]
    return known + sorted(set(planners) - set(known))


def table(flights: pd.DataFrame) -> pd.DataFrame:
    """One row per (layout, planner): n, counts, rates with Wilson intervals, delivery time, test vs paper."""
    rows = []
    for layout in sorted(flights.layout.unique()):
        fam = flights[flights.layout == layout]
        for planner in order(fam.planner.unique()):
            f = fam[fam.planner == planner]
            st = f.status_used.astype(str).to_numpy()
            n = len(st)
            row = {"layout": layout, "planner": planner, "seeds": f.seed.nunique(), "n": n}
            for what, code in (("delivered", DELIVERED), ("collisions", COLLISION), ("swing", SWING)):
                k = int(np.sum(st == code))
                lo, hi = wilson(k, n)
                row.update({what: k, f"{what}_rate": k / n if n else np.nan, f"{what}_lo": lo, f"{what}_hi": hi})
            for what, code in OTHER:
                row[what] = int(np.sum(st == code))
            per_seed = pd.DataFrame({"seed": f.seed.to_numpy(), "d": st == DELIVERED, "c": st == COLLISION}) \
                .groupby("seed").mean()  # each seed's delivery and collision rate
            row.update(delivered_seed_min=float(per_seed.d.min()), delivered_seed_max=float(per_seed.d.max()),
                       collisions_seed_min=float(per_seed.c.min()), collisions_seed_max=float(per_seed.c.max()))
            times = f.loc[st == DELIVERED, "settling_time_s"].to_numpy(float)
            times = times[np.isfinite(times)]  # the 10 ms flight's settling time; none where it did not settle
            row["delivery_time_median_s"] = float(np.median(times)) if times.size else np.nan
            row["delivery_time_n"] = int(times.size)
            for col in [c for c in f.columns if c.startswith(TUNED)]:  # one value per job: the median over seeds
                row[col[len(TUNED):] + "_median"] = float(f.groupby("path")[col].first().median())
            row.update(_against_paper(fam, planner))
            rows.append(row)
    out = pd.DataFrame(rows)
    if len(out):
        out["p_holm"] = np.nan
        for layout in out.layout.unique():
            m = (out.layout == layout) & out.p.notna()
            if m.any():
                out.loc[m, "p_holm"] = holm(out.loc[m, "p"].to_numpy(float))
    return out


def _against_paper(fam: pd.DataFrame, planner: str) -> dict:
    """Discordant delivery pairs against the paper's leader on the same (seed, scenario): b = only this planner
    delivers, c = only the paper's; McNemar's exact p."""
    if planner == "paper" or "paper" not in set(fam.planner):
        return {"pairs": 0, "b": 0, "c": 0, "p": np.nan, "p_min": np.nan}
    key = ["seed", "scenario_seed"]
    a = fam[fam.planner == planner].set_index(key).status_used.astype(str)
    p = fam[fam.planner == "paper"].set_index(key).status_used.astype(str)
    both = a.index.intersection(p.index)
    da, dp = (a.loc[both] == DELIVERED).to_numpy(), (p.loc[both] == DELIVERED).to_numpy()
    b, c = int(np.sum(da & ~dp)), int(np.sum(~da & dp))
    pv, pmin = mcnemar_exact(b, c)
    return {"pairs": len(both), "b": b, "c": c, "p": pv, "p_min": pmin}


TARGET = (0.95, 0.01)  # issue 20: delivery >= 95 %, collision <= 1 %, no swing failure


def meets_target(row) -> bool:
    """Whether one (layout, planner) row meets issue 20's target (:data:`TARGET`, no swing failure)."""
    return not shortfalls(row)


def shortfalls(row) -> list[str]:
    """How one (layout, planner) row misses the target, one phrase per criterion it misses (empty: it meets it)."""
    out = []
    if not row["delivered_rate"] >= TARGET[0]:
        out.append(f"delivery {100 * row['delivered_rate']:.1f} % < {100 * TARGET[0]:.0f} %")
    if not row["collisions_rate"] <= TARGET[1]:
        out.append(f"collision {100 * row['collisions_rate']:.1f} % > {100 * TARGET[1]:.0f} %")
    if row["swing"] != 0:
        out.append(f"{int(row['swing'])} swing failure{'s' if row['swing'] != 1 else ''}")
    return out


def best_planner(rows: pd.DataFrame, layout: str) -> str | None:
    """The best planner of ``layout`` (None without rows): one that meets the target before one that does not,
    then the highest delivery rate, the lowest collision rate, the lowest swing-failure rate (rates, not counts:
    planners may have different numbers of evaluated seeds)."""
    fam = rows[rows.layout == layout]
    if not len(fam):
        return None
    key = pd.DataFrame({"met": [meets_target(r) for r in fam.to_dict("records")], "d": fam.delivered_rate.to_numpy(),
                        "c": fam.collisions_rate.to_numpy(), "s": fam.swing_rate.to_numpy(),
                        "planner": fam.planner.to_numpy()})
    return str(key.sort_values(["met", "d", "c", "s"], ascending=[False, False, True, True], kind="stable")
               .iloc[0].planner)
