"""Delivery and success as the reports count them, with each final flight's 1 ms status (issue 19 items 5, 7).

A job re-flies its best gains at dt = 1 ms without early stop (sim/assess.py): ``J_fine_step`` and, since the
delivery-first cost, ``status_fine_step``. Every rate here counts a final flight **as flown at 1 ms** where its
status there differs from the one at the job's own step:

* the counted status is ``status_fine_step`` when the job recorded it, else ``status`` (older jobs);
* **delivered**: the counted status is ``reached`` (the payload settled at the target; no failure);
* the counted objective is ``J_fine_step`` when the status changed at 1 ms (the same objective, flown at 1 ms, so
  a flight that fails at 1 ms carries the failure's penalty), else the job's ``objective``;
* **success**: the counted objective within :data:`best_known.TOLERANCE` of J* (core/best_known.py).

Rates come with 95 % Wilson intervals (core/stats.py).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import best_known as ref
from .stats import wilson
from .tables import rate_pct

LARGE_ERROR = 0.01  # a J error above 1 % at dt = 1 ms is counted and named


def _col(df: pd.DataFrame, name: str) -> pd.Series:
    return df[name] if name in df else pd.Series([None] * len(df), index=df.index, dtype=object)


def counted_status(df: pd.DataFrame) -> pd.Series:
    """Per job: ``status_fine_step`` where the job recorded one, else ``status``."""
    fine = _col(df, "status_fine_step")
    return fine.where(fine.map(lambda s: isinstance(s, str) and s != ""), df["status"]).astype(str)


def changed_at_fine_step(df: pd.DataFrame) -> pd.Series:
    """Per job: its status at 1 ms differs from its status at the job's own step (False where not recorded)."""
    return counted_status(df) != df["status"].astype(str)


def counted_objective(df: pd.DataFrame) -> pd.Series:
    """Per job: ``J_ref`` (J_fine_step) where the status changed at 1 ms and it is known, else ``objective``."""
    fine = pd.to_numeric(_col(df, "J_ref"), errors="coerce").astype(float)
    use = changed_at_fine_step(df) & fine.notna()
    return df["objective"].astype(float).where(~use, fine)


def delivered(df: pd.DataFrame) -> pd.Series:
    """Per job: delivered (the counted status is ``reached``)."""
    return counted_status(df) == "reached"


def succeeded(df: pd.DataFrame, j_star: float, tolerance: float = ref.TOLERANCE) -> pd.Series:
    """Per job: the counted objective within ``tolerance`` of ``j_star``."""
    return pd.Series(ref.success(counted_objective(df), j_star, tolerance), index=df.index)


def rate_cell(k: int, n: int) -> str:
    """``k/n [lo, hi] %`` with the 95 % Wilson interval ('–' for n = 0)."""
    if not n:
        return "–"
    lo, hi = wilson(int(k), int(n))
    return f"{int(k)}/{int(n)} [{rate_pct(lo)}, {rate_pct(hi)}] %"


def delivery_table(df: pd.DataFrame, j_star: dict[str, float], layouts, variants_of) -> pd.DataFrame:
    """Optimiser x layout: delivered k/n, success against J* k/n (each with its Wilson interval), the median
    optimality gap of the counted objective, and how many flights changed status at 1 ms."""
    rows = []
    for lay in layouts:
        on = df[df.layout == lay]
        for var in variants_of(on):
            g = on[on.variant == var]
            n = len(g)
            k_del, k_ok = int(delivered(g).sum()), int(succeeded(g, j_star[lay]).sum())
            (dlo, dhi), (slo, shi) = wilson(k_del, n), wilson(k_ok, n)
            gap = ref.gap(counted_objective(g), j_star[lay])
            st = counted_status(g).value_counts()
            rows.append({"layout": lay, "variant": var, "n": n, "delivered": k_del, "delivered_low": dlo,
                         "delivered_high": dhi, "successes": k_ok, "success_low": slo, "success_high": shi,
                         "gap_median": float(np.median(gap)) if n else math.nan,
                         "changed_at_fine_step": int(changed_at_fine_step(g).sum()),
                         "not_delivered": "; ".join(f"{c} {s}" for s, c in st.items() if s != "reached")})
    return pd.DataFrame(rows)


def honesty(df: pd.DataFrame) -> dict:
    """How many final flights changed status at 1 ms (and how: 'timeout -> swing': count) and how many have a J
    error above :data:`LARGE_ERROR`; ``recorded``: the jobs that recorded a 1 ms status. ``large_by_status``: the
    flights above it per counted status (most first); ``delivered_known`` / ``delivered_large``: the same count
    among the delivered flights alone (a failed flight's J holds its error from the moment of failure for the rest
    of the horizon, so a failure declared at another time at 1 ms moves J far more than the integration does).
    ``plant_known`` / ``plant_large`` / ``plant_max`` / ``plant_changed``: the same for the jobs that recorded
    J with the plant alone at 1 ms (``J_plant_rel_error``, summary ``J_fine_plant_rel_error``: the integration's
    share of the error, the controllers still sampled at the job's dt) and how many of them end with another status
    there (``status_fine_plant``); ``sampling_only``: flights above LARGE_ERROR against everything at 1 ms but not
    with the plant alone (their error is the controllers' sampling)."""
    changed = changed_at_fine_step(df)
    how = (df.loc[changed, "status"].astype(str) + " -> " + counted_status(df)[changed]).value_counts()
    err = pd.to_numeric(_col(df, "J_rel_error"), errors="coerce").astype(float)
    fine = _col(df, "status_fine_step")
    large, known, done = err > LARGE_ERROR, err.notna(), delivered(df)
    by = counted_status(df)[large].value_counts()
    plant = pd.to_numeric(_col(df, "J_plant_rel_error"), errors="coerce").astype(float)
    plant_status = _col(df, "status_fine_plant")
    plant_set = plant_status.map(lambda s: isinstance(s, str) and s != "")
    return {"n": len(df), "recorded": int(fine.map(lambda s: isinstance(s, str) and s != "").sum()),
            "changed": int(changed.sum()), "how": {k: int(v) for k, v in how.items()},
            "error_known": int(known.sum()), "large_error": int(large.sum()),
            "large_by_status": {k: int(v) for k, v in sorted(by.items(), key=lambda kv: (-kv[1], kv[0]))},
            "delivered_known": int((known & done).sum()), "delivered_large": int((large & done).sum()),
            "plant_known": int(plant.notna().sum()), "plant_large": int((plant > LARGE_ERROR).sum()),
            "plant_max": float(plant.max()) if plant.notna().any() else math.nan,
            "plant_changed": int((plant_set & (plant_status != df["status"].astype(str))).sum()),
            "sampling_only": int((large & plant.notna() & (plant <= LARGE_ERROR)).sum())}
