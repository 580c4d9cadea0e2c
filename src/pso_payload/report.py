"""Report stage: ``python -m pso_payload.report SWEEP_DIR [SWEEP_DIR ...] --out reports/NAME``.

Reads only what the jobs wrote (``summary.json`` and the Parquet files, see ``tracking.py``); it
never reruns a simulation. Writes, into ``--out`` (built in a temporary directory next to it and
renamed into place, so a failed report never leaves a half-written one):

* ``fig3_convergence_<layout>``: global-best J against iteration per variant (median over seeds,
  interquartile band); ``fig4_xy_<layout>``: x-y paths of (a) the quadrotor and (b) the payload
  for one representative seed per variant (the median-J seed), fixed obstacles grey, moving ones
  at their initial (pink) and final (purple) positions; ``fig5_payload_error_<layout>`` and
  ``fig6_quad_error_<layout>``: position error in x, y, z against time. PNG and PDF.
* tables ``gains``, ``results``, ``stats``, ``jobs`` and ``not_used`` as Markdown, CSV and LaTeX;
* ``README.md``: every figure and table with text generated from the numbers (what matches the
  paper, what does not) and the code version the jobs came from.

Jobs: every ``summary.json`` under the given directories; a job directory (Hydra's ``.hydra/``)
without one, a failed job (``complete: false``), a complete job with a missing output file, a
duplicate (same variant, layout and seed found twice: the newest is used) and a job a sweep's
``multirun.yaml`` asked for but that has no directory are all listed in ``not_used``, never
dropped silently. An unreadable summary or Parquet file is an error naming the file.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from . import __version__
from . import report_stats as rs

SUMMARY, CONVERGENCE = "summary.json", "convergence.parquet"  # the names tracking.py writes
TRAJECTORY, OBSTACLES = "trajectory.parquet", "obstacles.parquet"
GAINS = ("k_mx", "k_my", "k_mz", "k_tx", "k_ty", "k_tz")
ORDER = ("classic", "tviw", "sapso", "de")
LABEL = {"classic": "classic PSO", "tviw": "PSO-TVIW", "sapso": "SAPSO", "de": "DE (baseline)"}
COLOR = {"classic": "tab:blue", "tviw": "tab:orange", "sapso": "tab:green", "de": "tab:gray"}
# §IV of the paper; its "k_m = diag([0.0649, 0646, 065])" for SAPSO is read as 0.0646, 0.065.
PAPER_GAINS = {
    "sapso": (0.0649, 0.0646, 0.065, 0.0122, 0.0121, 0.0123),
    "tviw": (0.0656, 0.0654, 0.0653, 0.0146, 0.0146, 0.014),
    "classic": (0.0622, 0.0625, 0.0624, 0.0086, 0.0085, 0.0086),
}
GRAZE_M = 0.05  # a final flight closer than this to an obstacle "grazes" it (README text)
SETTLE_BAND_M = 0.25  # per-axis settling: last time |e_axis| > this (the simulator's settling band)
NEEDED = {
    CONVERGENCE: ("iteration", "gbest"),
    TRAJECTORY: ("t_s", "quad_x_m", "quad_y_m", "payload_x_m", "payload_y_m",
                 *(f"{w}_err_{a}_m" for w in ("payload", "quad") for a in "xyz")),
    OBSTACLES: ("kind", "cx_m", "cy_m", "hx_m", "hy_m", "r_m", "vx_m_s", "vy_m_s", "moving"),
}


class ReportInputError(RuntimeError):
    """A job file is unreadable or malformed; the message names the file."""


# --------------------------------------------------------------------------- inputs


@dataclass
class Job:
    dir: Path
    summary: dict
    convergence: pd.DataFrame | None = None
    trajectory: pd.DataFrame | None = None
    obstacles: pd.DataFrame | None = None

    @property
    def key(self) -> tuple[str, str, int]:
        s = self.summary
        return (str(s.get("layout")), str(s.get("variant")), _int(s.get("seed")))


@dataclass
class Inputs:
    roots: list[Path]
    jobs: list[Job] = field(default_factory=list)  # complete, all outputs present, used
    not_used: list[dict] = field(default_factory=list)  # kind, layout, variant, seed, path, reason


def _int(v):
    try:
        return int(v)
    except (TypeError, ValueError):
        return -1


def read_summary(path: Path) -> dict:
    try:
        s = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReportInputError(f"{path}: unreadable summary ({type(exc).__name__}: {exc})") from None
    if not isinstance(s, dict) or not {"variant", "seed", "layout", "complete"} <= s.keys():
        raise ReportInputError(f"{path}: not a job summary (needs variant, seed, layout, complete)")
    return s


def read_parquet(path: Path, columns=None) -> pd.DataFrame:
    need = NEEDED.get(path.name, ())
    try:
        df = pq.read_table(path).to_pandas()
    except Exception as exc:  # noqa: BLE001 (pyarrow raises several types for damaged files)
        raise ReportInputError(f"{path}: unreadable Parquet ({type(exc).__name__}: {exc})") from None
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise ReportInputError(f"{path}: missing columns {missing}")
    return df[list(columns)] if columns is not None else df


def expected_grid(multirun_yaml: Path) -> set[tuple[str, str, int]]:
    """(layout, variant, seed) combinations a Hydra sweep asked for, from its multirun.yaml."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    try:
        cfg = OmegaConf.load(multirun_yaml)
        params = dict(OmegaConf.select(cfg, "hydra.sweeper.params") or {})
        task = list(OmegaConf.select(cfg, "hydra.overrides.task") or [])
        values = {"layout": [str(OmegaConf.select(cfg, "layout.name"))],
                  "variant": [str(OmegaConf.select(cfg, "variant.name"))], "seed": [str(cfg.get("seed", 0))]}
        parser = OverridesParser.create()
        for o in parser.parse_overrides([f"{k}={v}" for k, v in params.items()] + task):
            if o.key_or_group in values:  # later (command line) wins, as in Hydra's sweeper
                values[o.key_or_group] = (list(o.sweep_string_iterator()) if o.is_sweep_override()
                                          else [o.get_value_element_as_str()])
    except Exception as exc:  # noqa: BLE001
        raise ReportInputError(f"{multirun_yaml}: cannot read the sweep definition ({exc})") from None
    return {(lay, var, int(seed)) for lay, var, seed in itertools.product(values["layout"], values["variant"],
                                                                            values["seed"])}


def _skip(p: Path) -> bool:
    return any(part.startswith(".tmp-") for part in p.parts)


def discover(roots) -> Inputs:
    """Find every job under ``roots``; sort them into used jobs and the not-used list (no Parquet read yet)."""
    roots = [Path(r) for r in roots]
    inp = Inputs(roots=roots)
    found: dict[Path, dict | None] = {}
    sweeps: list[Path] = []
    for root in roots:
        if not root.is_dir():
            raise ReportInputError(f"{root}: no such directory")
        for p in root.rglob(SUMMARY):
            if not _skip(p):
                found[p.parent.resolve()] = read_summary(p)
        for p in root.rglob(".hydra"):
            if p.is_dir() and not _skip(p) and p.parent.resolve() not in found:
                found[p.parent.resolve()] = None
        sweeps += [p for p in root.rglob("multirun.yaml") if not _skip(p)]
    if not found:
        raise ReportInputError(f"no job (summary.json or .hydra/) under {', '.join(map(str, roots))}")

    def note(kind, d, s, reason):
        s = s or {}
        inp.not_used.append({"kind": kind, "layout": s.get("layout"), "variant": s.get("variant"),
                             "seed": s.get("seed"), "path": _rel(d), "reason": reason})

    best: dict[tuple, Job] = {}
    for d, s in sorted(found.items()):
        if s is None:
            note("missing", d, None, "job directory without summary.json (killed, or still running)")
        elif s.get("complete") is not True:
            note("failed", d, s, str(s.get("error") or f"status {s.get('status')}, complete = false"))
        elif absent := [n for n in NEEDED if not (d / n).is_file()]:
            note("incomplete outputs", d, s, "missing " + ", ".join(absent))
        else:
            job = Job(d, s)
            old = best.get(job.key)
            if old is not None:
                keep, drop = sorted([old, job], key=lambda j: (j.dir / SUMMARY).stat().st_mtime)[::-1]
                note("duplicate", drop.dir, drop.summary,
                     f"same layout, variant and seed as {_rel(keep.dir)} (newer, used)")
                job = keep
            best[job.key] = job
    inp.jobs = [best[k] for k in sorted(best, key=_sort_key)]

    for mr in sweeps:
        here = mr.parent.resolve()
        seen = {(str(s.get("layout")), str(s.get("variant")), _int(s.get("seed")))
                for d, s in found.items() if s is not None and here in d.parents}
        for lay, var, seed in sorted(expected_grid(mr) - seen):
            inp.not_used.append({"kind": "missing", "layout": lay, "variant": var, "seed": seed, "path": _rel(here),
                                 "reason": "in the sweep definition (multirun.yaml) but no job directory"})
    return inp


def load(inp: Inputs) -> Inputs:
    """Read the Parquet files of every used job (all of them, so a damaged file is always an error)."""
    for job in inp.jobs:
        job.convergence = read_parquet(job.dir / CONVERGENCE, ["iteration", "gbest"])
        job.trajectory = read_parquet(job.dir / TRAJECTORY, NEEDED[TRAJECTORY])
        job.obstacles = read_parquet(job.dir / OBSTACLES)
    return inp


def _rel(p: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def _sort_key(key):
    lay, var, seed = key
    return (lay != "paper", lay, ORDER.index(var) if var in ORDER else len(ORDER), var, seed)


def variants_of(df: pd.DataFrame) -> list[str]:
    present = set(df["variant"])
    return [v for v in ORDER if v in present] + sorted(present - set(ORDER))


def layouts_of(df: pd.DataFrame) -> list[str]:
    present = set(df["layout"])
    return (["paper"] if "paper" in present else []) + sorted(present - {"paper"})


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
        row["path"] = _rel(j.dir)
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
    failed = pd.DataFrame([r for r in not_used if r["kind"] in ("failed", "missing", "incomplete outputs")],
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
                "ok": int(st.get("ok", 0)), "collisions": int(st.get("collision", 0)),
                "diverged": int(st.get("diverged", 0)), "stuck": int(st.get("stuck", 0)),
                "failed_or_missing_jobs": int(((failed.layout == lay) & (failed.variant == var)).sum()),
                "wall_time_s_median": _nanmedian(g["wall_time_s"]), "wall_time_s_total": float(g["wall_time_s"].sum()),
            })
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


def _fmt(x, spec: str) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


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
        "J median": [_fmt(x, ".1f") for x in t.J_median],
        "J IQR": [f"{_fmt(a, '.1f')} – {_fmt(b, '.1f')}" for a, b in zip(t.J_q25, t.J_q75)],
        "settling [s]": [_fmt(x, ".2f") + (f" ({k} not settled)" if k else "") for x, k in zip(t.settling_time_s_median,
                                                                                               t.not_settled)],
        "min clearance [m] (median / min)": [f"{_fmt(a, '.3f')} / {_fmt(b, '.3f')}"
                                             for a, b in zip(t.min_clearance_m_median, t.min_clearance_m_min)],
        "max swing [deg]": [_fmt(x, ".1f") for x in t.max_swing_deg_median],
        "final error [m]": [_fmt(x, ".3f") for x in t.final_error_m_median],
        "collisions": t.collisions, "diverged / stuck": [f"{a} / {b}" for a, b in zip(t.diverged, t.stuck)],
        "failed or missing jobs": t.failed_or_missing_jobs,
        "wall time [s] (median / total)": [f"{_fmt(a, '.1f')} / {_fmt(b, '.1f')}"
                                           for a, b in zip(t.wall_time_s_median, t.wall_time_s_total)],
    })


def show_gains(t: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for r in t.to_dict("records"):
        ours = {g: _fmt(r[f"{g}_mean"], ".4f") + (f" ± {r[f'{g}_std']:.4f}" if math.isfinite(r[f"{g}_std"]) else "")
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
        "pairs": t.n, "median a": [_fmt(x, ".4g") for x in t.median_a], "median b": [_fmt(x, ".4g") for x in t.median_b],
        "median(a - b)": [_fmt(x, ".4g") for x in t.median_diff], "a lower": [f"{k}/{n}" for k, n in zip(t.a_lower, t.n)],
        "W": [_fmt(x, ".1f") for x in t.statistic],
        "p": [_fmt(x, ".3g") if ok else note for x, ok, note in zip(t.p, t.tested, t.note)],
        "p (Holm)": [_fmt(x, ".3g") if ok else note for x, ok, note in zip(t.p_holm, t.tested, t.note)],
        "r (rank-biserial)": [_fmt(x, "+.2f") for x in t.effect], "verdict": t.verdict,
    })


# --------------------------------------------------------------------------- figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path, stem: str) -> None:
    fig.savefig(out / f"{stem}.png", dpi=120, bbox_inches="tight")
    fig.savefig(out / f"{stem}.pdf", bbox_inches="tight", metadata={"CreationDate": None})
    _plt().close(fig)


def convergence_curves(jobs: list[Job]) -> np.ndarray:
    """(seeds, iterations) gbest; shorter runs (DE stops early) are held at their last value."""
    curves = [j.convergence.sort_values("iteration")["gbest"].to_numpy(float) for j in jobs]
    k = max(len(c) for c in curves)
    return np.array([np.concatenate([c, np.full(k - len(c), c[-1])]) for c in curves])


def fig3(out: Path, stem: str, layout: str, groups: dict[str, list[Job]]) -> dict:
    """(a) gbest J, median over seeds with the IQR band (log y if it spans > 10x); (b) the same minus the best
    final J of any run on the layout, on a log axis (the variants often differ by far less than J itself)."""
    plt = _plt()
    from matplotlib.ticker import MaxNLocator

    curves = {var: convergence_curves(jobs) for var, jobs in groups.items()}
    j_star = min(float(np.nanmin(c[:, -1])) for c in curves.values())
    floor = max(abs(j_star) * 1e-7, 1e-12)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.4))
    lo_hi, finals, band = [], {}, False
    for var, c in curves.items():
        it = np.arange(c.shape[1])
        med = np.nanmedian(c, axis=0)
        finals[var] = float(med[-1])
        style = dict(color=COLOR.get(var), ls="--" if var == "de" else "-")
        ax.plot(it, med, label=f"{LABEL.get(var, var)} (n = {c.shape[0]})", **style)
        bx.plot(it, np.maximum(med - j_star, floor), **style)
        lo_hi += [med.min(), med.max()]
        if c.shape[0] > 1:
            q1, q3 = np.nanpercentile(c, [25, 75], axis=0)
            ax.fill_between(it, q1, q3, color=COLOR.get(var), alpha=0.2, lw=0)
            bx.fill_between(it, np.maximum(q1 - j_star, floor), np.maximum(q3 - j_star, floor), color=COLOR.get(var),
                            alpha=0.2, lw=0)
            lo_hi += [q1.min(), q3.max()]
            band = True
    log = bool(min(lo_hi) > 0 and max(lo_hi) / min(lo_hi) > 10)
    if log:
        ax.set_yscale("log")
    bx.set_yscale("log")
    ax.set(ylabel="global-best fitness J", title="(a) global-best J" + (" (median, IQR band)" if band else ""))
    bx.set(ylabel=f"J - J*  (J* = {j_star:.1f})", title="(b) excess over the best final J of any run (log)")
    for a in (ax, bx):
        a.set_xlabel("iteration (0 = initial swarm)")
        a.xaxis.set_major_locator(MaxNLocator(integer=True))
        a.grid(alpha=0.3)
    ax.legend()
    fig.suptitle(f"Fig. 3: fitness convergence, layout '{layout}'")
    fig.tight_layout()
    _save(fig, out, stem)
    return {"log": log, "final_median": finals, "j_star": j_star}


def _draw_obstacles(ax, obs: pd.DataFrame, t_final: float) -> None:
    from matplotlib.patches import Circle, Rectangle

    def patch(r, dx, dy, **kw):
        cx, cy = r.cx_m + dx, r.cy_m + dy
        if r.kind == "cylinder":
            return Circle((cx, cy), r.r_m, **kw)
        return Rectangle((cx - r.hx_m, cy - r.hy_m), 2 * r.hx_m, 2 * r.hy_m, **kw)

    for r in obs.itertuples():
        if bool(r.moving):
            ax.add_patch(patch(r, 0, 0, fc="#f7a8d0", ec="#d0508f", alpha=0.8, lw=0.8, zorder=1))
            ax.add_patch(patch(r, r.vx_m_s * t_final, r.vy_m_s * t_final, fc="#8e44ad", ec="#5b2c6f", alpha=0.6,
                               lw=0.8, zorder=1))
            ax.annotate("", xy=(r.cx_m + r.vx_m_s * t_final, r.cy_m + r.vy_m_s * t_final), xytext=(r.cx_m, r.cy_m),
                        arrowprops=dict(arrowstyle="->", color="#5b2c6f", lw=0.6), zorder=2)
        else:
            ax.add_patch(patch(r, 0, 0, fc="0.7", ec="0.4", lw=0.8, zorder=1))


def fig4(out: Path, stem: str, layout: str, reps: dict[str, Job]) -> dict:
    plt = _plt()
    from matplotlib.patches import Patch

    first = next(iter(reps.values()))
    obs = first.obstacles
    t_final = max(float(j.trajectory["t_s"].iloc[-1]) for j in reps.values())
    start, target = first.summary.get("start"), first.summary.get("target")
    fig, axes = plt.subplots(1, 2, figsize=(10, 7))
    for ax, who, title in zip(axes, ("quad", "payload"), ("(a) quadrotor position", "(b) payload position")):
        _draw_obstacles(ax, obs, t_final)
        for k, (var, j) in enumerate(reps.items()):  # widest first, so overlapping paths stay visible
            tr = j.trajectory
            ax.plot(tr[f"{who}_x_m"], tr[f"{who}_y_m"], color=COLOR.get(var), lw=max(4.0 - 0.9 * k, 1.0), zorder=3,
                    ls="--" if var == "de" else "-", label=f"{LABEL.get(var, var)} (seed {j.summary['seed']})")
        if start and target:
            ax.plot(*start[:2], "ks", ms=7, zorder=4, label="start")
            ax.plot(*target[:2], "r*", ms=13, zorder=4, label="target")
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set(xlabel="x [m]", ylabel="y [m]", title=title)
        ax.grid(alpha=0.3)
    handles, _ = axes[1].get_legend_handles_labels()
    handles += [Patch(fc="0.7", ec="0.4", label="fixed obstacle"),
                Patch(fc="#f7a8d0", ec="#d0508f", label="moving, initial (t = 0)"),
                Patch(fc="#8e44ad", ec="#5b2c6f", alpha=0.6, label=f"moving, final (t = {t_final:.1f} s)")]
    fig.suptitle(f"Fig. 4: x-y plane, layout '{layout}' (median-J seed per variant)")
    fig.tight_layout(rect=(0, 0.15, 1, 0.97))
    fig.legend(handles=handles, loc="lower center", ncol=3, frameon=False, bbox_to_anchor=(0.5, 0.0))
    _save(fig, out, stem)
    return {"t_final": t_final}


def fig_errors(out: Path, stem: str, layout: str, reps: dict[str, Job], who: str, title: str) -> dict:
    """Figs 5 and 6: error components against time; returns per-variant per-axis settling times."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    settle = {}
    for var, j in reps.items():
        tr = j.trajectory
        t = tr["t_s"].to_numpy()
        settle[var] = {}
        for ax, a in zip(axes, "xyz"):
            e = tr[f"{who}_err_{a}_m"].to_numpy()
            ax.plot(t, e, color=COLOR.get(var), ls="--" if var == "de" else "-",
                    label=f"{LABEL.get(var, var)} (seed {j.summary['seed']})")
            outside = np.flatnonzero(np.abs(e) > SETTLE_BAND_M)
            if not outside.size:
                settle[var][a] = 0.0
            else:  # never settled if still outside at the end
                settle[var][a] = math.nan if outside[-1] == len(t) - 1 else float(t[outside[-1] + 1])
    for ax, a in zip(axes, "xyz"):
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel(f"e_{a} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}, layout '{layout}' (median-J seed per variant)")
    fig.tight_layout()
    _save(fig, out, stem)
    return settle


# --------------------------------------------------------------------------- README text (from the numbers)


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
    lines = []
    fin = f3["final_median"]
    order = sorted(fin, key=fin.get)
    spread = (fin[order[-1]] - fin[order[0]]) / abs(fin[order[0]]) if fin[order[0]] else math.nan
    lines.append(f"* **Fig. 3.** Median final global-best J, lowest first: "
                 + ", ".join(f"{LABEL.get(v, v)} {fin[v]:.1f}" for v in order)
                 + (f" (highest minus lowest: {100 * spread:.2g} % of J)" if len(order) > 1 else "") + "."
                 + (" The y axis is logarithmic (the curves span more than a factor 10)." if f3["log"] else ""))
    pso = [v for v in ("classic", "tviw", "sapso") if v in fin]
    if "classic" in pso and len(pso) > 1:
        others = [v for v in pso if v != "classic"]
        higher = all(fin["classic"] > fin[v] for v in others)
        tail = "; ".join(f"classic vs {LABEL[v]}: {_stat_phrase(stats, layout, 'J', 'classic', v)}" for v in others)
        lines.append(f"  The paper says classic PSO ends with the highest fitness and SAPSO does best. Here classic "
                     f"{'does' if higher else 'does not'} end highest among the PSO variants"
                     + (f", and SAPSO {'is' if min(pso, key=fin.get) == 'sapso' else 'is not'} the lowest"
                        if "sapso" in pso else "") + f" ({'matches' if higher else 'does not match'} the paper). "
                     + (f"Paired over seeds (final J of the best gains): {tail}." if tail else ""))
    if "de" in fin and pso:
        best_pso = min(pso, key=fin.get)
        lines.append(f"  The DE baseline (not in the paper) ends at {fin['de']:.1f}, "
                     f"{'below' if fin['de'] < fin[best_pso] else 'above'} the best PSO variant "
                     f"({LABEL[best_pso]}, {fin[best_pso]:.1f}); {_stat_phrase(stats, layout, 'J', 'de', best_pso)}.")
    r = res.set_index("variant")
    grazing = int((df_lay["min_clearance_m"] < GRAZE_M).sum())
    clear = {v: r.loc[v, "min_clearance_m_median"] for v in r.index}
    ferr = {v: r.loc[v, "final_error_m_median"] for v in r.index}
    if "sapso" in clear and len(clear) > 1:
        closest = min(clear, key=clear.get)
        lines.append(f"* **Fig. 4.** The paper says SAPSO's path passes closer to the obstacles and ends nearer the "
                     f"target. Median minimum clearance: " + ", ".join(f"{LABEL.get(v, v)} {clear[v]:.3g} m" for v in clear)
                     + f"; SAPSO {'is' if closest == 'sapso' else 'is not'} the closest. Median final payload error: "
                     + ", ".join(f"{LABEL.get(v, v)} {ferr[v]:.3g} m" for v in ferr)
                     + f"; SAPSO {'is' if min(ferr, key=ferr.get) == 'sapso' else 'is not'} the smallest. "
                     + f"{grazing} of {len(df_lay)} final flights pass within {GRAZE_M * 100:.0f} cm of an obstacle"
                     + (" (J = int t |e| dt rewards reaching the target early, not clearance)." if grazing else "."))
    for fig, settle, what in (("Fig. 5", s5, "payload"), ("Fig. 6", s6, "quadrotor")):
        ok = [v for v in settle if all(math.isfinite(settle[v][a]) for a in "xyz")]
        z_first = [v for v in ok if settle[v]["z"] < min(settle[v]["x"], settle[v]["y"])]
        per = "; ".join(f"{LABEL.get(v, v)} x {settle[v]['x']:.1f}, y {settle[v]['y']:.1f}, z {settle[v]['z']:.1f} s"
                        for v in settle)
        lines.append(f"* **{fig}.** Time after which the {what} error stays within {SETTLE_BAND_M} m per axis "
                     f"(representative seeds; NaN = never): {per}. The paper says z converges faster than x and y: "
                     f"true for {len(z_first)} of {len(settle)} variants.")
    st = {v: r.loc[v, "settling_time_s_median"] for v in r.index}
    if "classic" in st and any(v in st for v in ("tviw", "sapso")):
        both = [v for v in ("tviw", "sapso") if v in st]
        less = [v for v in both if st[v] < st["classic"]]
        lines.append(f"* **Settling time** (median over seeds, payload within {SETTLE_BAND_M} m): "
                     + ", ".join(f"{LABEL.get(v, v)} {st[v]:.2f} s" for v in st)
                     + f". The paper says SAPSO and PSO-TVIW settle sooner than classic PSO: here "
                     + _does(less, [v for v in both if v not in less]) + ". "
                     + "; ".join(f"{LABEL[v]} vs classic: {_stat_phrase(stats, layout, 'settling_time_s', v, 'classic')}"
                                 for v in both) + ".")
    return lines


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
    cv = np.nanmedian(np.concatenate([g[f"{k}_std"] / g[f"{k}_mean"] for k in GAINS]))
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


# --------------------------------------------------------------------------- the report


def _same_obstacles(jobs: list[Job]) -> bool:
    cols = ["cx_m", "cy_m", "hx_m", "hy_m", "r_m", "vx_m_s", "vy_m_s"]
    ref = jobs[0].obstacles[cols].to_numpy(float)
    return all(j.obstacles[cols].shape == ref.shape and np.allclose(j.obstacles[cols].to_numpy(float), ref)
               for j in jobs[1:])


def _git_commit() -> str | None:
    try:
        p = subprocess.run(["git", "-C", str(Path(__file__).resolve().parent), "rev-parse", "HEAD"],
                           capture_output=True, text=True, timeout=5)
        return p.stdout.strip() or None if p.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def build_report(roots, out) -> dict:
    """Build the whole report into ``out`` (atomically); returns a small summary of what was written."""
    out = Path(out)
    inp = load(discover(roots))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".tmp-{out.name}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        info = _write(inp, tmp)
        old = out.parent / f".old-{out.name}-{os.getpid()}"
        if out.exists():
            os.replace(out, old)
        os.replace(tmp, out)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return info


def _write(inp: Inputs, out: Path) -> dict:
    df = jobs_frame(inp) if inp.jobs else pd.DataFrame(columns=["layout", "variant", "seed", "J"])
    md: list[str] = ["# pso-payload report", ""]
    md += [f"Built by `python -m pso_payload.report {' '.join(_rel(r) for r in inp.roots)}` from the jobs' files only "
           f"(no simulation rerun). Report code: pso-payload {__version__}, commit {_git_commit() or 'unknown'}.", ""]
    if len(df):
        ver = df.groupby(["package_version", "git_commit"], dropna=False).size()
        md += ["**Code version of the jobs:** " + "; ".join(f"pso-payload {v} at commit `{c}` ({n} jobs)"
                                                             for (v, c), n in ver.items())
               + ((" **(mixed code versions: jobs resume by config hash, not by commit; delete the sweep directory to rerun "
                  "everything on one commit)**") if len(ver) > 1 else "")
               + ".", ""]
        budget = df.groupby(["particles", "iterations", "dt_s", "horizon_s"], dropna=False).size()
        md += ["**Budget:** " + "; ".join(f"{p} particles x {i} iterations, dt {d} s, horizon {h} s ({n} jobs)"
                                          for (p, i, d, h), n in budget.items())
               + (" **(mixed budgets: the comparison mixes different settings)**" if len(budget) > 1 else "") + ".", ""]
    kinds = pd.Series([r["kind"] for r in inp.not_used]).value_counts().to_dict()
    md += [f"**Jobs:** {len(df)} used; " + (", ".join(f"{n} {k}" for k, n in kinds.items()) or "none failed or missing")
           + " (listed under *Jobs not used*).", ""]

    written = {"figures": [], "tables": []}
    tables = []
    if len(df):
        res = results_table(df, inp.not_used)
        gains = gains_table(df)
        stats = stats_table(df)
        tables = [("results", res, show_results(res), "Results per layout and variant (final flight of the best gains; "
                   "median over seeds, IQR = 25th - 75th percentile)."),
                  ("gains", gains, show_gains(gains), "Optimised gains per variant (mean ± std over seeds) and the "
                   "paper's §IV values."),
                  ("stats", stats, show_stats(stats) if len(stats) else stats,
                   "Paired comparisons over seeds (Wilcoxon signed-rank, Holm within each scope and value; r = "
                   "rank-biserial of a - b, negative = a lower; settling time of a flight that never settled = the horizon).")]
        for lay in layouts_of(df):
            sub = df[df.layout == lay]
            groups = {v: [j for j in inp.jobs if j.key[0] == lay and j.key[1] == v] for v in variants_of(sub)}
            reps = {v: next(j for j in groups[v] if j.key[2] == representative(sub, lay, v)) for v in groups}
            names = [f"fig3_convergence_{lay}", f"fig4_xy_{lay}", f"fig5_payload_error_{lay}", f"fig6_quad_error_{lay}"]
            f3 = fig3(out, names[0], lay, groups)
            f4 = fig4(out, names[1], lay, reps)
            s5 = fig_errors(out, names[2], lay, reps, "payload", "Fig. 5: payload position error")
            s6 = fig_errors(out, names[3], lay, reps, "quad", "Fig. 6: quadrotor position error (to its final reference)")
            written["figures"] += names
            same = _same_obstacles([j for js in groups.values() for j in js])
            reps_txt = ", ".join(f"{LABEL.get(v, v)} seed {j.summary['seed']} (J = {j.summary['J']:.1f}, median of "
                                 f"{len(groups[v])})" for v, j in reps.items())
            md += [f"## Layout `{lay}`", "", *narrative_layout(lay, sub, res[res.layout == lay], stats, f3, s5, s6), "",
                   f"Representative (median-J) seeds in Figs. 4-6: {reps_txt}.", ""]
            if not same:
                md += [f"**Warning:** the jobs on layout `{lay}` do not all have the same obstacles (layout overrides?); "
                       "Fig. 4 shows those of the first representative job.", ""]
            caps = [f"Fig. 3: (a) global-best J against iteration (median over seeds, band = interquartile range"
                    f"{', log scale' if f3['log'] else ''}); (b) the same minus J* = {f3['j_star']:.1f}, the best final "
                    "J of any run on this layout, on a log axis.",
                    f"Fig. 4: x-y plane, (a) quadrotor and (b) payload. Fixed obstacles grey; moving obstacles at "
                    f"t = 0 (pink) and at t = {f4['t_final']:.1f} s, the end of the longest plotted flight (purple).",
                    "Fig. 5: payload position error (target - payload) in x, y, z.",
                    "Fig. 6: quadrotor position error to its final reference (target raised by the cable length)."]
            for name, cap in zip(names, caps):
                md += [f"![{cap}]({name}.png)", "", f"*{cap}* ([PDF]({name}.pdf))", ""]
        md += ["## Summary against the paper", "", *narrative_gains(gains), *narrative_stats(stats), ""]
    job_cols = ["layout", "variant", "seed", "status", "J", "settling_time_s", "min_clearance_m", "max_swing_rad",
                "final_error_m", "wall_time_s", *GAINS, "git_commit", "path"]
    jobs_num = df[[c for c in job_cols if c in df]] if len(df) else df
    jobs_shown = jobs_num.copy()
    for c in jobs_shown.columns:
        if jobs_shown[c].dtype.kind == "f":
            jobs_shown[c] = [_fmt(x, ".6g") for x in jobs_shown[c]]
    nu = pd.DataFrame(inp.not_used, columns=["kind", "layout", "variant", "seed", "path", "reason"])
    tables += [("jobs", jobs_num, jobs_shown, "Every job used (values as in its summary.json)."),
               ("not_used", nu, nu, "Jobs not used: missing, failed, incomplete outputs or duplicates.")]
    md += ["## Tables", ""]
    for stem, num, shown, cap in tables:
        body = write_table(out, stem, num, shown, cap)
        written["tables"].append(stem)
        md += [f"### {stem}", "", cap + f" ([CSV]({stem}.csv), [LaTeX]({stem}.tex))", "",
               body if len(shown) else "(none)\n", ""]
    (out / "README.md").write_text("\n".join(md))
    return {"jobs": len(df), "not_used": len(inp.not_used), **written}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.report", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep (or job) directories; summary.json files are found recursively")
    ap.add_argument("--out", required=True, help="report directory, e.g. reports/paper")
    a = ap.parse_args(argv)
    try:
        info = build_report(a.dirs, a.out)
    except ReportInputError as exc:
        print(f"pso_payload.report: error: {exc}", file=sys.stderr)
        return 2
    print(f"report {a.out}: {info['jobs']} jobs used, {info['not_used']} not used (listed), "
          f"{len(info['figures'])} figures, {len(info['tables'])} tables")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
