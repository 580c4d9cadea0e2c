"""Runs table: ``python -m pso_payload.runs DIR [DIR ...] [--out FILE] [--all-columns]``.

Gathers every job under the given sweep (or run) directories into one table, printed and written
as Parquet (default ``<first DIR>/runs.parquet``). A job is a directory holding ``summary.json``
, Hydra's ``.hydra/`` or a job lock file. ``status`` is the summary's, except: ``running`` (no manifest and another
process holds the job's lock), ``incomplete`` (no summary, or no manifest: killed, or still
running on another host), ``corrupt`` (the manifest does not match the files: ``error`` names
every bad file), ``unreadable`` (summary.json is not a JSON object). Jobs whose directory could not
take their summary (read-only, full) are read from the sweep's ``failed_jobs.jsonl``. Failed jobs
keep their error message. Gains become the columns k_mx .. k_tz.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from . import locks, manifest
from . import tracking as tk

DISPLAY = ("job", "variant", "layout", "seed", "status", "complete", "J", "settling_time_s", "final_error_m",
           "min_clearance_m", "max_swing_rad", "wall_time_s", "error")


def job_dirs(roots) -> list[tuple[Path, Path]]:
    """(root, job dir) for every directory under ``roots`` holding a job (summary.json, .hydra/ or a job lock)."""
    found: dict[Path, Path] = {}
    for root in map(Path, roots):
        if not root.exists():
            raise FileNotFoundError(f"no such directory: {root}")
        root = root.resolve()
        for p in [*root.rglob(tk.SUMMARY), *root.rglob(".hydra"), *root.rglob(locks.LOCK)]:
            if p.name == ".hydra" and not p.is_dir():
                continue
            found.setdefault(p.parent.resolve(), root)
    return sorted(((r, d) for d, r in found.items()), key=lambda rd: str(rd[1]))


def _summary(d: Path) -> dict:
    """The job's summary with ``status`` / ``complete`` / ``error`` saying what is really there."""
    path = d / tk.SUMMARY
    if not path.is_file():
        s = {"complete": False, "status": "incomplete", "error": "no summary.json (interrupted or still running)"}
        overrides = d / ".hydra" / "overrides.yaml"
        if overrides.is_file():
            s["overrides"] = [ln[2:].strip() for ln in overrides.read_text().splitlines() if ln.startswith("- ")]
    else:
        try:
            s = tk.read_json(path)
        except (OSError, ValueError) as exc:
            s = {"complete": False, "status": "unreadable", "error": f"{type(exc).__name__}: {exc}"}
        if not isinstance(s, dict):
            s = {"complete": False, "status": "unreadable",
                 "error": f"{tk.SUMMARY} is not a JSON object (a {type(s).__name__})"}
        elif s.get("complete") is True and (problems := manifest.check(d, (tk.SUMMARY, *tk.OUTPUTS))):
            missing = not (d / tk.MANIFEST).exists()
            s.update(complete=False, status="incomplete" if missing else "corrupt", error="; ".join(problems))
    if not (d / tk.MANIFEST).exists() and (who := locks.holder(d)):
        s.update(status="running", error=f"running: locked by {who}")
    return s


def _row(root: Path, d: Path, s: dict | None = None) -> dict:
    s = dict(_summary(d) if s is None else s)
    gains = s.pop("gains", None)
    gains = gains if isinstance(gains, dict) else {}
    for name in tk.GAIN_COLUMNS:
        s[name] = gains.get(name)
    for key, value in list(s.items()):  # lists and dicts (start, target, overrides, config, ...) as JSON text
        if isinstance(value, (list, dict)):
            s[key] = json.dumps(value, sort_keys=True)
    s["job"] = str(d.relative_to(root)) if d != root else "."
    s["job_dir"] = str(d)
    return s


def recorded_failures(roots) -> list[tuple[Path, Path, dict]]:
    """(root, job dir, summary) from every ``failed_jobs.jsonl`` under ``roots`` (the last line per job wins)."""
    out: dict[Path, tuple[Path, Path, dict]] = {}
    for root in map(Path, roots):
        root = root.resolve()
        for f in sorted(root.rglob(tk.FAILURES)):
            for line in f.read_text(errors="replace").splitlines():
                try:
                    rec = json.loads(line)
                except ValueError:
                    continue
                if isinstance(rec, dict) and rec.get("job"):
                    d = (f.parent / str(rec["job"])).resolve()
                    out[d] = (root, d, {k: v for k, v in rec.items() if k not in ("job", "job_dir")})
    return list(out.values())


def runs_table(roots) -> pd.DataFrame:
    """One row per job under ``roots`` (see module docstring)."""
    dirs = job_dirs(roots)
    rows = [_row(root, d) for root, d in dirs]
    seen = {d for _, d in dirs}
    rows += [_row(root, d, s) for root, d, s in recorded_failures(roots) if d not in seen]
    df = pd.DataFrame(rows)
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
    out.parent.mkdir(parents=True, exist_ok=True)
    with tk.atomic_path(out) as tmp:
        df.to_parquet(tmp, index=False)
    cols = list(df.columns) if args.all_columns else [c for c in DISPLAY if c in df.columns]
    with pd.option_context("display.width", 200, "display.max_columns", None, "display.max_colwidth", 60):
        print(df[cols].to_string(index=False))
    n_ok = int((df["complete"] == True).sum())  # noqa: E712 (object column)
    print(f"\n{len(df)} job(s): {n_ok} complete, {len(df) - n_ok} failed or incomplete -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
