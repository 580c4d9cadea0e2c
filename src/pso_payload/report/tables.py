"""Report stage, tables: per-job frame, results, gains and statistics, and their writers
(Markdown, CSV, LaTeX)."""

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..pipeline.summary import STATUS_MEANING
from . import stats as rs
from .inputs import GAINS, LABEL, PAPER_GAINS, Inputs, rel_path, layouts_of, variants_of

# how a final flight ended, in the results table (sim.settings.STATUS without "pruned": a recorded
# re-flight is never bounded)
FLIGHT_STATUSES = ("reached", "timeout", "collision", "diverged", "stuck", "swing")
STATUS_LEGEND = "Statuses of the final flights: " + "; ".join(f"{s} = {STATUS_MEANING[s]}" for s in FLIGHT_STATUSES) + "."


# --------------------------------------------------------------------------- per-job table and aggregates


def jobs_frame(inp: Inputs) -> pd.DataFrame:
    """One row per used job: the summary's scalars and gains (values exactly as in summary.json)."""
    rows = []
    for j in inp.jobs:
        s = j.summary
        row = {k: s.get(k) for k in ("layout", "variant", "seed", "status", "J", "settling_time_s", "min_clearance_m",
                                     "max_swing_rad", "final_error_m", "path_length_m", "wall_time_s", "evaluations",
                                     "particles", "iterations", "horizon_s", "dt_s", "package_version", "git_commit",
                                     "config_hash")}
        row.update({g: (s.get("gains") or {}).get(g) for g in GAINS})
        row["path"] = rel_path(j.dir)
        rows.append(row)
    df = pd.DataFrame(rows)
    for c in ("J", "settling_time_s", "min_clearance_m", "max_swing_rad", "final_error_m", "path_length_m",
              "wall_time_s", "horizon_s", "dt_s", *GAINS):
        if c in df:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    return df


def representative(df: pd.DataFrame, layout: str, variant: str) -> int:
    """The median-J seed (lower median for an even count) of one layout and variant."""
    sub = df[(df.layout == layout) & (df.variant == variant)].sort_values(["J", "seed"])
    return int(sub["seed"].iloc[(len(sub) - 1) // 2])


def results_table(df: pd.DataFrame, not_used: list[dict]) -> pd.DataFrame:
    failed = pd.DataFrame([r for r in not_used if r["kind"] in ("failed", "missing", "incomplete outputs", "corrupt")],
                          columns=["layout", "variant", "kind"])
    rows = []
    for lay in layouts_of(df):
        for var in variants_of(df[df.layout == lay]):
            g = df[(df.layout == lay) & (df.variant == var)]
            st = g["status"].value_counts()
            J = g["J"].to_numpy()
            rows.append({
                "layout": lay, "variant": var, "n": len(g),
                "J_median": np.median(J), "J_q25": np.percentile(J, 25), "J_q75": np.percentile(J, 75),
                "settling_time_s_median": _nanmedian(g["settling_time_s"]),
                "not_settled": int(g["settling_time_s"].isna().sum()),
                "min_clearance_m_median": _nanmedian(g["min_clearance_m"]),
                "min_clearance_m_min": float(g["min_clearance_m"].min()),
                "max_swing_deg_median": math.degrees(_nanmedian(g["max_swing_rad"])),
                "final_error_m_median": _nanmedian(g["final_error_m"]),
                **{name: int(st.get(name, 0)) for name in FLIGHT_STATUSES},
                "failed_or_missing_jobs": int(((failed.layout == lay) & (failed.variant == var)).sum()),
            })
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


def gains_table(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for lay in layouts_of(df):
        for var in variants_of(df[df.layout == lay]):
            g = df[(df.layout == lay) & (df.variant == var)]
            row = {"layout": lay, "variant": var, "n": len(g)}
            for k, name in enumerate(GAINS):
                row[f"{name}_mean"] = float(g[name].mean())
                row[f"{name}_std"] = float(g[name].std(ddof=1)) if len(g) > 1 else math.nan
                row[f"{name}_paper"] = PAPER_GAINS[var][k] if var in PAPER_GAINS else math.nan
            rows.append(row)
    return pd.DataFrame(rows)


def stats_table(df: pd.DataFrame) -> pd.DataFrame:
    """Paired comparisons of every two variants on J and settling time; one Holm family per (scope, value)."""
    d = df.copy()
    # a flight that never settled (or ended in a collision) counts as settling at the horizon
    if "horizon_s" in d:
        d["settling_time_s"] = d["settling_time_s"].fillna(d["horizon_s"])
    scopes = [(lay, d[d.layout == lay], ("seed",)) for lay in layouts_of(d)]
    if len(scopes) > 1:
        scopes.append(("all layouts", d, ("layout", "seed")))
    out = [rs.compare_variants(sub, value, variants_of(sub), pair_on=on, family=name)
           for name, sub, on in scopes for value in ("J", "settling_time_s")]
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


# --------------------------------------------------------------------------- table writers


def fmt(x, spec: str) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


def sig(x, digits: int = 3) -> str:
    """``digits`` significant digits without an exponent for metre-scale values (0.000123, 12.3, 4570)."""
    if x is None or not math.isfinite(float(x)):
        return "–"
    x = float(x)
    if x == 0:
        return "0"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(x))))
    return f"{x:.{decimals}f}"


def markdown(df: pd.DataFrame) -> str:
    cells = [[str(c) for c in df.columns]] + [[str(v).replace("|", "\\|") for v in r] for r in df.itertuples(index=False)]
    line = lambda r: "| " + " | ".join(r) + " |"  # noqa: E731
    return "\n".join([line(cells[0]), "|" + "|".join("---" for _ in df.columns) + "|", *map(line, cells[1:])]) + "\n"


_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
        "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "±": r"$\pm$", "–": "--", "≤": r"$\le$",
        "…": r"\dots{}", "§": r"\S{}"}


def latex(df: pd.DataFrame, caption: str, label: str) -> str:
    esc = lambda v: "".join(_TEX.get(ch, ch) for ch in str(v))  # noqa: E731
    head = " & ".join(esc(c) for c in df.columns) + r" \\"
    body = [" & ".join(esc(v) for v in r) + r" \\" for r in df.itertuples(index=False)]
    return "\n".join([r"\begin{table}[ht]", r"\centering", rf"\caption{{{esc(caption)}}}", rf"\label{{tab:{label}}}",
                      r"\begin{tabular}{" + "l" * len(df.columns) + "}", r"\hline", head, r"\hline", *body, r"\hline",
                      r"\end{tabular}", r"\end{table}", ""])


def write_table(out: Path, stem: str, numeric: pd.DataFrame, shown: pd.DataFrame, caption: str) -> str:
    """CSV = full-precision numbers; Markdown and LaTeX = the formatted view. Returns the Markdown."""
    numeric.to_csv(out / f"{stem}.csv", index=False)
    md = markdown(shown)
    (out / f"{stem}.md").write_text(f"{caption}\n\n{md}")
    (out / f"{stem}.tex").write_text(latex(shown, caption, stem))
    return md


def show_results(t: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "layout": t.layout, "variant": t.variant.map(lambda v: LABEL.get(v, v)), "n": t.n,
        "J median": [fmt(x, ".1f") for x in t.J_median],
        "J IQR": [f"{fmt(a, '.1f')} – {fmt(b, '.1f')}" for a, b in zip(t.J_q25, t.J_q75)],
        "settling [s]": [fmt(x, ".2f") + (f" ({k} not settled)" if k else "") for x, k in zip(t.settling_time_s_median,
                                                                                               t.not_settled)],
        "min clearance [m] (median / min)": [f"{sig(a)} / {sig(b)}"
                                             for a, b in zip(t.min_clearance_m_median, t.min_clearance_m_min)],
        "max swing [deg]": [fmt(x, ".1f") for x in t.max_swing_deg_median],
        "final error [m]": [sig(x) for x in t.final_error_m_median],
        **{name: t[name] for name in FLIGHT_STATUSES},
        "failed or missing jobs": t.failed_or_missing_jobs,
    })


def show_wall_times(t: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({"layout": t.layout, "variant": t.variant.map(lambda v: LABEL.get(v, v)), "n": t.n,
                         "wall time [s] (median / total)": [f"{fmt(a, '.1f')} / {fmt(b, '.1f')}" for a, b in
                                                            zip(t.wall_time_s_median, t.wall_time_s_total)]})


def show_gains(t: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for r in t.to_dict("records"):
        ours = {g: fmt(r[f"{g}_mean"], ".4f") + (f" ± {r[f'{g}_std']:.4f}" if math.isfinite(r[f"{g}_std"]) else "")
                for g in GAINS}
        rows.append({"layout": r["layout"], "variant": LABEL.get(r["variant"], r["variant"]),
                     "source": f"ours (mean ± std, n = {r['n']})", **ours})
        if r["variant"] in PAPER_GAINS:
            rows.append({"layout": r["layout"], "variant": LABEL[r["variant"]], "source": "paper §IV",
                         **{g: f"{r[f'{g}_paper']:.4f}" for g in GAINS}})
    return pd.DataFrame(rows)


def show_stats(t: pd.DataFrame) -> pd.DataFrame:
    lab = lambda v: LABEL.get(v, v)  # noqa: E731
    return pd.DataFrame({
        "scope": t.family, "value": t.value, "a vs b": [f"{lab(a)} vs {lab(b)}" for a, b in zip(t.a, t.b)],
        "pairs": t.n, "median a": [fmt(x, ".4g") for x in t.median_a], "median b": [fmt(x, ".4g") for x in t.median_b],
        "median(a - b)": [fmt(x, ".4g") for x in t.median_diff], "a lower": [f"{k}/{n}" for k, n in zip(t.a_lower, t.n)],
        "W": [fmt(x, ".1f") for x in t.statistic],
        "p": [fmt(x, ".3g") if ok else note for x, ok, note in zip(t.p, t.tested, t.note)],
        "p (Holm)": [fmt(x, ".3g") if ok else note for x, ok, note in zip(t.p_holm, t.tested, t.note)],
        "r (rank-biserial)": [fmt(x, "+.2f") for x in t.effect], "verdict": t.verdict,
    })


