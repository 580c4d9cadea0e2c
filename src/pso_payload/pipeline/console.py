"""What ``python -m pso_payload.run`` says on the console at the end: one line per job, the failures, the next commands.

Read from the job directories (jobdir.read_job / iter_jobs: the same rule as every reader), so it
is the same with every launcher (basic, joblib, Ray, submitit): the main process prints it after
Hydra returns (see ``pipeline/run.py``).
Hydra tells where the run or sweep went through :class:`RecordDirectory`, a Hydra callback
(``hydra.callbacks.summary`` in ``conf/config.yaml``) that only records the directory.

Also the shared vocabulary of what a user reads: :data:`STATUS_MEANING` (every ``status`` a
``summary.json`` can hold) and the number formatting of log lines and tables (:func:`num`,
:func:`qty`: ``40.8 s``, and ``-`` for a missing or non-finite value). Light on purpose (no
pandas, numba or rerun): the CLI imports it before any job runs.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from hydra.experimental.callback import Callback

from . import best_known
from .jobdir import COMPLETE, INCOMPLETE, RECORDING, SUMMARY, JobRecord, JobSummary, iter_jobs, read_job, recorded_busy

# What each status of summary.json means (the flight statuses are sim.statuses.STATUS).
STATUS_MEANING = {
    "reached": "the payload settled at the target (final error <= sim.settle_radius)",
    "timeout": "the horizon ended the flight before the payload settled at the target: a failure with a penalty "
               "growing with the remaining error under cost=delivery (the default), no failure under cost=time / safe",
    "collision": "the quadrotor, cable or payload came closer than sim.collision_margin to an obstacle",
    "diverged": "non-finite state, tilt beyond sim.tilt_limit or position beyond sim.position_limit",
    "stuck": "the virtual leader stalled away from the target (slower than planner.stuck_speed for "
             "planner.stuck_time)",
    "swing": "the cable swung beyond sim.swing_limit from the vertical (quadrotor to payload), a failure",
    "pruned": "stopped early by the optimiser's bound (J is a lower bound); never a recorded flight",
    "failed": "the job raised an error (see its error); no flight was recorded",
    "incomplete": "no summary.json or no manifest.json: the job was killed or is still running",
    "damaged": "a file does not match the job's manifest, or summary.json is unreadable or contradicts the job's "
               "convergence.parquet (the error names it); resume redoes it",
    "running": "another live process holds the job's lock and runs it (e.g. a second sweep in the same directory); "
               "rerun the command after it ends to pick up what it did not finish",
    "busy": "busy, not run: another live process holds the job's directory for a different config; its files are "
            "not this job's result; rerun the command after that process ends",
}
FAILED = ("failed", "incomplete", "damaged", "busy")  # the command exits 1 when a job ends in one of these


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


# --------------------------------------------------------------------------- the jobs


@dataclass(frozen=True)
class Row:
    """One job of the end-of-run summary: its :class:`~.jobdir.JobRecord` as this run sees it."""

    job: str  # directory relative to the run or sweep directory
    dir: Path
    status: str  # the flight's status when complete, else failed / incomplete / damaged / running / busy
    complete: bool
    error: str | None
    skipped: bool  # complete outputs kept by resume (written before this command started)
    summary: JobSummary | None

    @property
    def recording(self) -> bool:
        return self.complete and (self.dir / RECORDING).is_file()


def job_row(rec: JobRecord, since: float | None = None) -> Row:
    """The row of one job; ``since``: when the command started (older complete outputs were kept by resume; an
    older busy_jobs.jsonl record is from another command)."""
    s, busy = rec.summary, recorded_busy(rec.dir)
    if busy is not None and since is not None and busy.time >= since:
        why = f"busy, not run: locked by {busy.holder} (this job: config {busy.config_hash})"
        return Row(rec.name, rec.dir, "busy", False, why, False, s)
    if rec.state == COMPLETE:
        kept = since is not None and (rec.dir / SUMMARY).stat().st_mtime < since
        return Row(rec.name, rec.dir, s.status, True, None, kept, s)
    if rec.state == INCOMPLETE and rec.holder:
        return Row(rec.name, rec.dir, "running", False, f"locked by {rec.holder}", False, s)
    return Row(rec.name, rec.dir, rec.state, False, rec.reason, False, s)


def job_rows(directory, subdirs: Iterable[str | None] | None, since: float | None = None) -> list[Row]:
    """The rows of a run (``subdirs=[""]``) or sweep; ``None`` (unknown job directories): every job found."""
    root = Path(directory)
    subdirs = list(subdirs) if subdirs is not None else [None]
    if any(s is None for s in subdirs):
        return [job_row(rec, since) for rec in iter_jobs([root])] if root.is_dir() else []
    return [job_row(read_job(root / s if s else root, root), since) for s in subdirs]


def job_name(variant, seed, layout) -> str:
    """How log lines name a job: ``classic seed=0 layout=paper``."""
    return f"{variant or '-'} seed={num(seed, 'd')} layout={layout or '-'}"


def failures(rows: list[Row]) -> list[Row]:
    return [r for r in rows if r.status in FAILED]


# --------------------------------------------------------------------------- the text


def shown(path) -> str:
    """A path relative to the working directory when it is below it, else absolute."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(Path.cwd().resolve())) or "."
    except ValueError:
        return str(p)


def delivered(r: Row) -> str:
    """yes / no for a complete job (the final flight reached the target without a failure, at the production step
    and, where it was flown again at 1 ms, there too); '-' for a job without a flight."""
    if not r.complete or r.summary is None:
        return "-"
    fine = r.summary.status_fine_step
    if r.status != "reached":
        return "no"
    return "yes" if fine in (None, "reached") else f"no (at 1 ms: {fine})"


def gap_cell(r: Row, refs: dict) -> str:
    """The job's objective against the layout's J* (best_known.Reference), e.g. ``+234 %``; '-' if none applies."""
    s = r.summary
    ref = refs.get(s.layout) if r.complete and s is not None else None
    if ref is None:
        return "-"
    gap, note = ref.gap(s.objective if s.objective is not None else s.J, s.config)
    if gap is None:
        return "-"
    return f"{100 * gap:+.3g} %" + (" (?)" if note else "")


def _cells(r: Row, refs: dict) -> tuple[str, ...]:
    s = r.summary or JobSummary()
    return (r.job, str(s.variant or "-"), num(s.seed, "d"), str(s.layout or "-"),
            r.status + (" (kept)" if r.skipped else ""), delivered(r), num(s.J, ".6g"), gap_cell(r, refs),
            qty(s.final_error_m, "m", ".3g"), qty(s.min_clearance_m, "m", ".3g"), qty(s.wall_time_s, "s", ".1f"))


def _table(rows: list[Row], refs: dict) -> list[str]:
    head = ("job", "variant", "seed", "layout", "status", "delivered", "J", "gap to J*", "final error",
            "min clearance", "wall")
    cells = [head] + [_cells(r, refs) for r in rows]
    width = [max(len(c[i]) for c in cells) for i in range(len(head))]
    return ["  " + "  ".join(c.ljust(w) for c, w in zip(line, width)).rstrip() for line in cells]


def render(rows: list[Row], directory, mode: str, reference: Path | None = None) -> str:
    """The end-of-run text: header with status counts, the jobs (with the gap to the layout's best known J from
    ``reference``, a best_known.json; default: best_known.find()), failures, status legend, next commands."""
    where = shown(directory)
    reference = best_known.find() if reference is None else reference
    refs = best_known.read(reference)
    counts: dict[str, int] = {}
    for r in rows:
        counts[r.status] = counts.get(r.status, 0) + 1
    tally = ", ".join(f"{n} {s}" for s, n in counts.items())
    what = "sweep" if mode == "multirun" else "run"
    lines = [f"== pso_payload.run: {what} {where}: {len(rows)} job(s): {tally or 'none found'}"]
    lines += _table(rows, refs) if rows else ["  (no job directory found)"]
    lines += gap_lines(rows, refs, reference)
    lines += clearance_lines(rows)
    bad = failures(rows)
    if bad:
        lines += [f"failed ({len(bad)}):"] + [f"  {r.job}: {r.error or r.status}" for r in bad]
    lines += ["status:"] + [f"  {s} = {STATUS_MEANING.get(s, '?')}" for s in counts]
    if any(r.skipped for r in rows):
        lines += ["  (kept) = complete outputs of an earlier run with the same config were kept (job.resume)"]
    recorded = [r for r in rows if r.recording]
    arg = shlex.quote(where)  # the commands paste back into a shell, spaces and all
    lines += ["next:",
              f"  python -m pso_payload.runs {arg}    # runs table of every job (also written as runs.parquet)",
              f"  python -m pso_payload.report {arg} --out reports/NAME    # figures 3-6, tables, statistics"]
    if recorded:
        target = where if mode == "multirun" and len(recorded) > 1 else shown(recorded[0].dir)
        lines += [f"  python -m pso_payload.view {shlex.quote(target)}    # the recorded flight(s) in a browser (rerun web viewer)"]
    return "\n".join(lines)


def gap_lines(rows: list[Row], refs: dict, reference: Path | None) -> list[str]:
    """Where J* comes from, and what '-' and '(?)' in the gap column mean (nothing when no job has a flight)."""
    if not any(r.complete for r in rows):
        return []
    if not refs:
        return ["gap to J*: no best known J (reports/reference/best_known.json) was found or readable"]
    lines = [f"gap to J* = (J - J*) / J*, J* the best known J of the layout in {shown(reference)}"]
    notes = {gap_note for r in rows if r.complete and r.summary is not None and r.summary.layout in refs
             for gap_note in [refs[r.summary.layout].gap(r.summary.objective if r.summary.objective is not None
                                                          else r.summary.J, r.summary.config)[1]] if gap_note}
    if "J* is for other settings" in notes:
        lines.append("  - = J* was found with other settings (not only optimiser, budget and seed): no gap shown")
    if "settings of J* not recorded" in notes:
        lines.append("  (?) = the file does not record the settings J* was found with: not checked")
    return lines


def clearance_lines(rows: list[Row]) -> list[str]:
    """Whether every complete job's final flight kept the configured collision margin (sim.collision_margin)."""
    flown = [(r.job, r.summary.min_clearance_m, r.summary.collision_margin_m) for r in rows
             if r.complete and isinstance(r.summary.min_clearance_m, (int, float))
             and isinstance(r.summary.collision_margin_m, (int, float))]
    if not flown:
        return []
    below = [job for job, clearance, margin in flown if clearance < margin]
    margins = sorted({margin for _, _, margin in flown})
    lowest = min(clearance for _, clearance, _ in flown)
    m = " / ".join(qty(x, "m", "g") for x in margins)
    if not below:
        return [f"clearance: every final flight kept the collision margin (sim.collision_margin = {m}); "
                f"smallest clearance {qty(lowest, 'm', '.3g')}"]
    return [f"clearance: {len(below)} of {len(flown)} final flight(s) came closer than the collision margin ({m}): "
            + ", ".join(below) + " (they collided)"]


NOT_DONE = {"failed": "failed", "incomplete": "did not finish (incomplete)", "damaged": "damaged",
            "busy": "not run (busy)"}  # failure_line's words per status of FAILED


def failure_line(rows: list[Row]) -> str:
    """One line for stderr naming the jobs that did not complete ('' when none): how many of each kind, in words
    that say what happened (a job stopped before it ran is not said to have failed), then each job."""
    bad = failures(rows)
    if not bad:
        return ""
    counts = {k: sum(r.status == k for r in bad) for k in FAILED}
    kinds = [(n, NOT_DONE.get(k, k)) for k, n in counts.items() if n]
    head = f"{kinds[0][0]} of {len(rows)} job(s) {kinds[0][1]}" + "".join(f", {n} {w}" for n, w in kinds[1:])
    return f"pso_payload.run: {head}: " + "; ".join(f"{r.job} ({r.status})" for r in bad)
