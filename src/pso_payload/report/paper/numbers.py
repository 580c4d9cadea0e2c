"""Paper report, the numbers: results, per-layout J* and speed floor, gains and statistics per layout and variant
(from collect.jobs_frame). Their formatted views are in show.py."""

import math

import numpy as np
import pandas as pd

from ...pipeline.evaluate import wilson
from ...pipeline.console import STATUS_MEANING
from ..core import best_known as ref
from ..core import delivery as dl
from ..core import stats as rs
from ..core.gain_columns import columns_of
from ..core.style import GAINS, layouts_of, variants_of

# how a final flight ended, in the results table (sim.statuses.STATUS without "pruned": a recorded
# re-flight is never bounded)
FLIGHT_STATUSES = ("reached", "timeout", "collision", "diverged", "stuck", "swing")
STATUS_LEGEND = "Statuses of the final flights: " + "; ".join(f"{s} = {STATUS_MEANING[s]}" for s in FLIGHT_STATUSES) + "."
# §IV of the paper; its "k_m = diag([0.0649, 0646, 065])" for SAPSO is read as 0.0646, 0.065.
PAPER_GAINS = {
    "sapso": (0.0649, 0.0646, 0.065, 0.0122, 0.0121, 0.0123),
    "tviw": (0.0656, 0.0654, 0.0653, 0.0146, 0.0146, 0.014),
    "classic": (0.0622, 0.0625, 0.0624, 0.0086, 0.0085, 0.0086),
}


# --------------------------------------------------------------------------- aggregates


def _share(num, den) -> float:
    num, den = float(np.nansum(num)), float(np.nansum(den))
    return num / den if den > 0 else math.nan


def results_table(df: pd.DataFrame, not_used: list[dict], j_star: dict[str, float] | None = None,
                  tolerance: float = ref.TOLERANCE) -> pd.DataFrame:
    """Per layout x variant: J, optimality gap and success rate against ``j_star`` (default: the best run of the
    layout), the delivery rate, J's numerical error, the speed floor's share, pruning, clearance against the margin,
    statuses. Success, gap and delivery count each final flight with its 1 ms status (core/delivery.py); the status
    columns are the statuses at the job's own step, ``changed_at_fine_step`` how many differ at 1 ms."""
    failed = pd.DataFrame([r for r in not_used if r["kind"] in ("failed", "missing", "incomplete outputs", "corrupt")],
                          columns=["layout", "variant", "kind"])
    j_star = j_star or {lay: float(g["objective"].min()) for lay, g in df.groupby("layout")}
    rows = []
    for lay in layouts_of(df):
        on = df[df.layout == lay]
        optimum = on.sort_values(["objective", "variant", "seed"]).iloc[0]  # the layout's best run (its floor share)
        for var in variants_of(on):
            g = df[(df.layout == lay) & (df.variant == var)]
            st = g["status"].value_counts()
            counted = dl.counted_status(g).value_counts()  # the 1 ms status where recorded
            J = g["J"].to_numpy()
            gap = ref.gap(dl.counted_objective(g), j_star[lay])
            ok = int(dl.succeeded(g, j_star[lay], tolerance).sum())
            lo, hi = wilson(ok, len(g))
            k_del = int(dl.delivered(g).sum())
            dlo, dhi = wilson(k_del, len(g))
            margin = g["collision_margin_m"]
            below = (g["min_clearance_m"] < margin) if margin.notna().any() else pd.Series(False, index=g.index)
            rows.append({
                "layout": lay, "variant": var, "n": len(g),
                "J_median": np.median(J), "J_q25": np.percentile(J, 25), "J_q75": np.percentile(J, 75),
                "J_star": j_star[lay], "gap_median": float(np.median(gap)), "gap_q25": float(np.percentile(gap, 25)),
                "gap_q75": float(np.percentile(gap, 75)), "successes": ok, "success_rate": ok / len(g),
                "success_low": lo, "success_high": hi, "delivered": k_del, "delivered_rate": k_del / len(g),
                "delivered_low": dlo, "delivered_high": dhi,
                "changed_at_fine_step": int(dl.changed_at_fine_step(g).sum()),
                "J_rel_error_median": _nanmedian(g["J_rel_error"]), "J_rel_error_max": _nanmax(g["J_rel_error"]),
                "floor_share_median": _nanmedian(g["floor_share"]),
                "floor_share_layout_best": float(optimum["floor_share"]),
                "settling_time_s_median": _nanmedian(g["settling_time_s"]),
                "not_settled": int(g["settling_time_s"].isna().sum()),
                "min_clearance_m_median": _nanmedian(g["min_clearance_m"]),
                "min_clearance_m_min": float(g["min_clearance_m"].min()),
                "collision_margin_m": _nanmedian(margin),
                "below_margin": int(below.sum()),
                "below_margin_not_collision": int((below & (g["status"] != "collision")).sum()),
                "max_swing_deg_median": math.degrees(_nanmedian(g["max_swing_rad"])),
                "final_error_m_median": _nanmedian(g["final_error_m"]),
                "pruned_evaluations": int(np.nansum(g["pruned_evaluations"])), "evaluations": int(np.nansum(g["evaluations"])),
                "pruned_share": _share(g["pruned_evaluations"], g["evaluations"]),
                "pruned_flight_steps": int(np.nansum(g["pruned_flight_steps"])),
                "flight_steps": int(np.nansum(g["flight_steps"])),
                "pruned_steps_share": _share(g["pruned_flight_steps"], g["flight_steps"]),
                **{name: int(st.get(name, 0)) for name in FLIGHT_STATUSES},
                **{f"counted_{name}": int(counted.get(name, 0)) for name in FLIGHT_STATUSES},
                "failed_or_missing_jobs": int(((failed.layout == lay) & (failed.variant == var)).sum()),
            })
    return pd.DataFrame(rows)


def layouts_table(df: pd.DataFrame, best: dict) -> pd.DataFrame:
    """Per layout: jobs, seeds per variant, J* and where it comes from, the best run and the speed floor."""
    rows = []
    for lay in layouts_of(df):
        g = df[df.layout == lay]
        b = best[lay]
        run = g[(g.variant == b.best_run_variant) & (g.seed == b.best_run_seed)].iloc[0]
        seeds = g.groupby("variant")["seed"].nunique()
        rows.append({"layout": lay, "jobs": len(g), "variants": int(g["variant"].nunique()),
                     "seeds_min": int(seeds.min()), "seeds_max": int(seeds.max()), "J_star": b.J_star,
                     "J_star_source": b.source, "J_reference": b.J_reference, "reference_by": b.reference_by,
                     "best_run": b.best_run, "best_run_J": b.best_run_J, "run_beat_reference": b.beaten,
                     "J_floor": float(run["J_floor"]), "best_run_J_time": float(run["J_time"]),
                     "best_run_floor_share": float(run["floor_share"]),
                     "floor_share_median": _nanmedian(g["floor_share"])})
    return pd.DataFrame(rows)


def wall_times(df: pd.DataFrame) -> pd.DataFrame:
    """Wall time per layout and variant (median, total): provenance, not a result (it changes every run)."""
    rows = [{"layout": lay, "variant": var, "n": len(g), "wall_time_s_median": _nanmedian(g["wall_time_s"]),
             "wall_time_s_total": float(g["wall_time_s"].sum())}
            for lay in layouts_of(df) for var in variants_of(df[df.layout == lay])
            for g in [df[(df.layout == lay) & (df.variant == var)]]]
    return pd.DataFrame(rows)


def _nanmedian(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.nanmedian(x)) if np.isfinite(x).any() else math.nan


def _nanmax(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.nanmax(x)) if np.isfinite(x).any() else math.nan


def gains_table(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for lay in layouts_of(df):
        for var in variants_of(df[df.layout == lay]):
            g = df[(df.layout == lay) & (df.variant == var)]
            row = {"layout": lay, "variant": var, "n": len(g)}
            for k, name in enumerate(columns_of(df)):  # the six, then tuned planner parameters (no paper value)
                row[f"{name}_mean"] = float(g[name].mean())
                row[f"{name}_std"] = float(g[name].std(ddof=1)) if len(g) > 1 else math.nan
                row[f"{name}_paper"] = PAPER_GAINS[var][k] if var in PAPER_GAINS and k < len(GAINS) else math.nan
            rows.append(row)
    return pd.DataFrame(rows)


def stats_table(df: pd.DataFrame) -> pd.DataFrame:
    """Paired comparisons of every two variants on J and settling time; one Holm family per (scope, value).

    J comparisons carry J's numerical error (each variant's median ``J_rel_error`` in the scope)."""
    d = df.copy()
    # a flight that never settled (or ended in a collision) counts as settling at the horizon
    if "horizon_s" in d:
        d["settling_time_s"] = d["settling_time_s"].fillna(d["horizon_s"])
    scopes = [(lay, d[d.layout == lay], ("seed",)) for lay in layouts_of(d)]
    if len(scopes) > 1:
        scopes.append(("all layouts", d, ("layout", "seed")))
    out = []
    for name, sub, on in scopes:
        err = {v: _nanmedian(g["J_rel_error"]) for v, g in sub.groupby("variant")} if "J_rel_error" in sub else {}
        for value in ("J", "settling_time_s"):
            out.append(rs.compare_variants(sub, value, variants_of(sub), pair_on=on, family=name,
                                           rel_error=err if value == "J" else None))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()
