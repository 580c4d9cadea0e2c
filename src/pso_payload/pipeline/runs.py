"""Runs table: ``python -m pso_payload.runs DIR [DIR ...] [--out FILE] [--all-columns]``.

Gathers every job under the given sweep (or run) directories into one table, printed and written
as Parquet (default ``<first DIR>/runs.parquet``). The jobs are those of jobdir.iter_jobs, one row each
(the JobSummary's fields). ``status`` is the summary's, except: ``running`` (no manifest and another
process holds the job's lock), ``incomplete`` (no summary, or no manifest: killed, or still
running on another host), ``damaged`` (a file does not match the manifest, summary.json is not a
summary, or it contradicts convergence.parquet: ``error`` names every problem). Jobs whose directory could not
take their summary (read-only, full) are read from the sweep's ``failed_jobs.jsonl``. Failed jobs
keep their error message. Gains become the columns k_mx .. k_tz (and a job's tuned planner parameters,
summary ``gain_names``, e.g. cbf_gamma).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from ..sim.gains import GAIN_NAMES
from .jobdir import COMPLETE, FAILED, INCOMPLETE, JobRecord, JobSummary, iter_jobs
from .jobfiles import atomic_path

DISPLAY = ("job", "variant", "layout", "seed", "status", "complete", "J", "settling_time_s", "final_error_m",
           "min_clearance_m", "max_swing_rad", "wall_time_s", "error")


def _status(rec: JobRecord) -> tuple[str, str | None]:
    """(status, error) of the table: the summary's when complete or failed, else what is really there."""
    if rec.state == COMPLETE:
        return rec.summary.status, None
    if rec.state == INCOMPLETE and rec.holder:
        return "running", f"running: locked by {rec.holder}"
    return (rec.summary.status or FAILED, rec.reason) if rec.state == FAILED else (rec.state, rec.reason)


def _row(rec: JobRecord) -> dict:
    s = rec.summary or JobSummary(overrides=_overrides(rec.dir))
    row = s.to_dict()
    row.pop("version")
    gains = row.pop("gains")
    gains = gains if isinstance(gains, dict) else {}
    for name in dict.fromkeys(GAIN_NAMES + tuple(gains)):
        row[name] = gains.get(name)
    for key, value in list(row.items()):  # lists and dicts (start, target, overrides, config, ...) as JSON text
        if isinstance(value, (list, dict)):
            row[key] = json.dumps(value, sort_keys=True)
    row["status"], row["error"] = _status(rec)
    row["complete"] = rec.complete
    row["job"] = rec.name
    row["job_dir"] = str(rec.dir)
    return row


def _overrides(d: Path) -> list[str]:
    """The overrides in ``.hydra/overrides.yaml`` of a job that has no summary."""
    path = d / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return []
    return [ln[2:].strip() for ln in path.read_text().splitlines() if ln.startswith("- ")]


def runs_table(roots) -> pd.DataFrame:
    """One row per job under ``roots`` (see module docstring)."""
    df = pd.DataFrame([_row(rec) for rec in iter_jobs(roots)])
    if df.empty:
        return df
    first = [c for c in ("job", "variant", "layout", "seed", "status", "complete", "J") if c in df.columns]
    return df[first + [c for c in df.columns if c not in first]]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.runs", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep or run directories")
    ap.add_argument("--out", help="Parquet file to write (default: <first dir>/runs.parquet)")
    ap.add_argument("--all-columns", action="store_true", help="print every column")
    args = ap.parse_args(argv)
    try:
        df = runs_table(args.dirs)
    except FileNotFoundError as exc:
        print(f"pso_payload.runs: {exc}", file=sys.stderr)
        return 2
    if df.empty:
        print(f"pso_payload.runs: no jobs under {', '.join(args.dirs)}", file=sys.stderr)
        return 1
    out = Path(args.out) if args.out else Path(args.dirs[0]) / "runs.parquet"
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(out) as tmp:
            df.to_parquet(tmp, index=False)
    except OSError as exc:  # a full disk, a read-only directory: one line, the previous table unchanged
        print(f"pso_payload.runs: error: could not write {out}: {exc.strerror or exc}; the previous table (if any) "
              "is unchanged", file=sys.stderr)
        return 1
    cols = list(df.columns) if args.all_columns else [c for c in DISPLAY if c in df.columns]
    with pd.option_context("display.width", 200, "display.max_columns", None, "display.max_colwidth", 60):
        print(df[cols].to_string(index=False))
    n_ok = int((df["complete"] == True).sum())  # noqa: E712 (object column)
    print(f"\n{len(df)} job(s): {n_ok} complete, {len(df) - n_ok} failed or incomplete -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
