"""What ``python -m pso_payload.run`` says at the end: one line per job, the failures, the next commands.

Read from the jobs' own ``summary.json`` files, so it is the same with every launcher (basic,
joblib, Ray, submitit): the main process prints it after Hydra returns (see ``pipeline/run.py``).
Hydra tells where the run or sweep went through :class:`RecordDirectory`, a Hydra callback
(``hydra.callbacks.summary`` in ``conf/config.yaml``) that only records the directory.

Also the shared vocabulary of what a user reads: :data:`STATUS_MEANING` (every ``status`` a
``summary.json`` can hold) and the number formatting of log lines and tables (:func:`num`,
:func:`qty`: ``40.8 s``, and ``-`` for a missing or non-finite value). Light on purpose (no
pandas, numba or rerun): the CLI imports it before any job runs.
"""

from __future__ import annotations

import json
import math
import os
import shlex
from pathlib import Path
from typing import Any, Iterable

from hydra.experimental.callback import Callback

SUMMARY = "summary.json"  # = tracking.SUMMARY (tracking imports pyarrow; checked by a test)
RECORDING = "recording.rrd"  # = tracking.RECORDING
MANIFEST = "manifest.json"  # = tracking.MANIFEST: written last, the completion marker
FAILURES = "failed_jobs.jsonl"  # = tracking.FAILURES: jobs whose directory could not take their summary

# What each status of summary.json means (the flight statuses are sim.settings.STATUS).
STATUS_MEANING = {
    "reached": "the payload settled at the target (final error <= sim.settle_radius)",
    "timeout": "no failure, but the horizon (sim.horizon) ended the flight before the payload settled at the target",
    "collision": "the quadrotor, cable or payload came closer than sim.collision_margin to an obstacle",
    "diverged": "non-finite state, tilt beyond sim.tilt_limit or position beyond sim.position_limit",
    "stuck": "the virtual leader stalled away from the target (slower than planner.stuck_speed for "
             "planner.stuck_time)",
    "swing": "the cable swung beyond sim.swing_limit from the vertical (quadrotor to payload), a failure",
    "pruned": "stopped early by the optimiser's bound (J is a lower bound); never a recorded flight",
    "failed": "the job raised an error (see its error); no flight was recorded",
    "incomplete": "no summary.json or no manifest.json: the job was killed or is still running",
    "running": "another live process holds the job's lock and runs it (e.g. a second sweep in the same directory); "
               "rerun the command after it ends to pick up what it did not finish",
}
FAILED = ("failed", "incomplete")


def num(x: Any, spec: str = ".4g") -> str:
    """A number for people: ``format(x, spec)``; ``-`` for None, NaN and non-numbers."""
    if isinstance(x, bool) or x is None:
        return "-"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "-"
    if not math.isfinite(v):
        return "-"
    if spec.endswith("d"):
        return format(int(v), spec) if v.is_integer() else format(v, "g")
    return format(v, spec)


def qty(x: Any, unit: str, spec: str = ".4g") -> str:
    """``num`` with a unit (``40.8 s``); just ``-`` when the value is missing."""
    s = num(x, spec)
    return s if s == "-" else f"{s} {unit}"


# --------------------------------------------------------------------------- where Hydra wrote


_STARTED: dict[str, Any] = {}


class RecordDirectory(Callback):
    """Hydra callback: remembers the run (``hydra.run.dir``) or sweep (``hydra.sweep.dir``) directory."""

    def on_run_start(self, config, **kwargs) -> None:
        _STARTED.update(mode="run", directory=str(config.hydra.run.dir))

    def on_multirun_start(self, config, **kwargs) -> None:
        _STARTED.update(mode="multirun", directory=str(config.hydra.sweep.dir))


def started() -> dict[str, Any]:
    """``{"mode": "run" | "multirun", "directory": ...}`` of the last run in this process, else ``{}``."""
    return dict(_STARTED)


def forget() -> None:
    _STARTED.clear()


# --------------------------------------------------------------------------- the jobs' summaries


def read_job(job_dir: Path, name: str, since: float | None = None) -> dict[str, Any]:
    """One row of the summary from ``job_dir/summary.json`` (``incomplete`` when there is none).

    ``since``: the time the command started; a summary older than that was kept by resume (``skipped``).
    """
    row: dict[str, Any] = {"job": name, "dir": job_dir, "status": "incomplete", "complete": False,
                           "error": "no summary.json (killed, or still running)", "skipped": False,
                           "recording": (job_dir / RECORDING).is_file()}
    path = job_dir / SUMMARY
    try:
        s = json.loads(path.read_text())
    except FileNotFoundError:
        from .locks import holder

        if who := holder(job_dir):
            row.update(status="running", error=f"locked by {who}")
        elif rec := _recorded_failure(job_dir):
            row.update({k: rec.get(k) for k in ("variant", "seed", "layout", "error")}, status="failed")
        return row
    except (OSError, ValueError) as exc:
        row.update(status="failed", error=f"unreadable {path.name}: {exc}")
        return row
    if not isinstance(s, dict):
        row.update(status="failed", error=f"{path.name} is not a JSON object")
        return row
    row.update({k: s.get(k) for k in ("variant", "seed", "layout", "status", "J", "final_error_m", "wall_time_s",
                                      "settling_time_s", "complete", "error", "min_clearance_m", "collision_margin_m")})
    # the manifest's presence, not its hashes: this run just wrote it, or resume checked it before keeping the job
    row["complete"] = s.get("complete") is True and (job_dir / MANIFEST).is_file()
    if s.get("complete") is True and not row["complete"]:
        row.update(status="incomplete", error=f"no {MANIFEST} (killed before the job finished)")
    if not row["complete"] and row["status"] not in FAILED:
        row["status"] = "failed"
    row["skipped"] = since is not None and path.stat().st_mtime < since
    return row


def _recorded_failure(job_dir: Path) -> dict | None:
    """The last record of ``job_dir`` in its sweep's failed_jobs.jsonl, else None."""
    try:
        lines = (job_dir.parent / FAILURES).read_text(errors="replace").splitlines()
    except OSError:
        return None
    found = None
    for line in lines:
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if isinstance(rec, dict) and rec.get("job") == job_dir.name:
            found = rec
    return found


def job_rows(directory, subdirs: Iterable[str | None] | None, since: float | None = None) -> list[dict[str, Any]]:
    """The rows of a run (``subdirs=[""]``) or sweep; ``None`` (unknown job directories): every job found."""
    root = Path(directory)
    subdirs = list(subdirs) if subdirs is not None else [None]
    if any(s is None for s in subdirs):
        found = sorted({p.parent for p in root.rglob(SUMMARY)} | {p.parent for p in root.rglob(".hydra") if p.is_dir()})
        subdirs = [os.path.relpath(d, root) for d in found if not any(x.startswith(".tmp-") for x in d.parts)]
    return [read_job(root / s if s else root, s or ".", since) for s in subdirs]


def job_name(variant, seed, layout) -> str:
    """How log lines name a job: ``classic seed=0 layout=paper``."""
    return f"{variant or '-'} seed={num(seed, 'd')} layout={layout or '-'}"


def failures(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r["status"] in FAILED]


# --------------------------------------------------------------------------- the text


def shown(path) -> str:
    """A path relative to the working directory when it is below it, else absolute."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(Path.cwd().resolve())) or "."
    except ValueError:
        return str(p)


def _table(rows: list[dict[str, Any]]) -> list[str]:
    head = ("job", "variant", "seed", "layout", "status", "J", "final error", "min clearance", "wall")
    cells = [head] + [(r["job"], str(r.get("variant") or "-"), num(r.get("seed"), "d"), str(r.get("layout") or "-"),
                       r["status"] + (" (kept)" if r["skipped"] else ""), num(r.get("J"), ".6g"),
                       qty(r.get("final_error_m"), "m", ".3g"), qty(r.get("min_clearance_m"), "m", ".3g"),
                       qty(r.get("wall_time_s"), "s", ".1f"))
                      for r in rows]
    width = [max(len(c[i]) for c in cells) for i in range(len(head))]
    return ["  " + "  ".join(c.ljust(w) for c, w in zip(row, width)).rstrip() for row in cells]


def render(rows: list[dict[str, Any]], directory, mode: str) -> str:
    """The end-of-run text: header with status counts, the jobs, failures, status legend, next commands."""
    where = shown(directory)
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    tally = ", ".join(f"{n} {s}" for s, n in counts.items())
    what = "sweep" if mode == "multirun" else "run"
    lines = [f"== pso_payload.run: {what} {where}: {len(rows)} job(s): {tally or 'none found'}"]
    lines += _table(rows) if rows else ["  (no job directory found)"]
    lines += clearance_lines(rows)
    bad = failures(rows)
    if bad:
        lines += [f"failed ({len(bad)}):"] + [f"  {r['job']}: {r.get('error') or r['status']}" for r in bad]
    lines += ["status:"] + [f"  {s} = {STATUS_MEANING.get(s, '?')}" for s in counts]
    if any(r["skipped"] for r in rows):
        lines += ["  (kept) = complete outputs of an earlier run with the same config were kept (job.resume)"]
    recorded = [r for r in rows if r["recording"] and r["complete"]]
    arg = shlex.quote(where)  # the commands paste back into a shell, spaces and all
    lines += ["next:",
              f"  python -m pso_payload.runs {arg}    # runs table of every job (also written as runs.parquet)",
              f"  python -m pso_payload.report {arg} --out reports/NAME    # figures 3-6, tables, statistics"]
    if recorded:
        target = where if mode == "multirun" and len(recorded) > 1 else shown(recorded[0]["dir"])
        lines += [f"  python -m pso_payload.view {shlex.quote(target)}    # the recorded flight(s) in a browser (rerun web viewer)"]
    return "\n".join(lines)


def clearance_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Whether every complete job's final flight kept the configured collision margin (sim.collision_margin)."""
    flown = [r for r in rows if r["complete"] and isinstance(r.get("min_clearance_m"), (int, float))
             and isinstance(r.get("collision_margin_m"), (int, float))]
    if not flown:
        return []
    below = [r for r in flown if r["min_clearance_m"] < r["collision_margin_m"]]
    margins = sorted({r["collision_margin_m"] for r in flown})
    lowest = min(r["min_clearance_m"] for r in flown)
    m = " / ".join(qty(x, "m", "g") for x in margins)
    if not below:
        return [f"clearance: every final flight kept the collision margin (sim.collision_margin = {m}); "
                f"smallest clearance {qty(lowest, 'm', '.3g')}"]
    return [f"clearance: {len(below)} of {len(flown)} final flight(s) came closer than the collision margin ({m}): "
            + ", ".join(r["job"] for r in below) + " (they collided)"]


def failure_line(rows: list[dict[str, Any]]) -> str:
    """One line for stderr naming the failed jobs ('' when none failed)."""
    bad = failures(rows)
    if not bad:
        return ""
    return (f"pso_payload.run: {len(bad)} of {len(rows)} job(s) failed: "
            + "; ".join(f"{r['job']} ({r['status']})" for r in bad))
