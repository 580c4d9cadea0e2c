"""Reuse of identical jobs and the studies' pre-flight, both on ``run.plan`` (the pre-flight of ``python -m
pso_payload.run``).

Reuse: a planned job whose config hash a complete, intact job elsewhere has is read, not run.

The hashes of the planned jobs are :func:`pipeline.run.plan`'s (the pre-flight of ``python -m
pso_payload.run``: the sweep expanded as Hydra's basic sweeper does, every job composed, built and
hashed), so a job counts as identical exactly when the job pipeline's own resume would skip it.
Only ``job.*`` switches (recording, progress) may differ; jobs there that the study did not plan
(other seeds, layouts, budgets) are not used.
"""

from __future__ import annotations

from pathlib import Path

from ..jobdir import iter_jobs
from .spec import StudyError, Sweep, regroup


def index(dirs: list[Path]) -> dict[str, Path]:
    """config_hash -> job directory, for every complete and intact job (``jobdir.iter_jobs``) under ``dirs``."""
    try:
        jobs = [r for r in iter_jobs(dirs) if r.complete]
    except FileNotFoundError as exc:
        raise StudyError(f"--reuse: {exc}") from None
    found: dict[str, Path] = {}
    for r in jobs:
        if isinstance(r.summary.config_hash, str):
            found.setdefault(r.summary.config_hash, r.dir)
    return found


def _plan(sweep: Sweep, axes) -> list:
    from ..config import ConfigError
    from ..run import parse_args, plan

    try:
        p = plan(parse_args(["-m", *sweep.fixed, *(f"{k}={','.join(v)}" for k, v in axes)]))
    except ConfigError as exc:
        raise StudyError(f"sweep {sweep.name}: {exc}") from None
    return list(zip(p.jobs, p.hashes))


def preflight(sweeps: list[Sweep]) -> None:
    """Validate every sweep before any runs: each value of each key with the other keys at their first value
    (so a bad value anywhere in any sweep stops the study before its first job); StudyError names it."""
    for sw in sweeps:
        if not sw.axes:
            _plan(sw, [])
        first = [(k, v[:1]) for k, v in sw.axes]
        for i, (key, values) in enumerate(sw.axes):
            if len(values) > 1 or i == 0:
                _plan(sw, [*first[:i], (key, values), *first[i + 1:]])


def planned_hashes(sweep: Sweep) -> list[tuple[dict[str, str], str | None]]:
    """(job overrides on the sweep's axes, config hash) of every job of ``sweep``, from ``run.plan``."""
    keys = [k for k, _ in sweep.axes]
    out = []
    for job, h in _plan(sweep, sweep.axes):
        given = dict(o.split("=", 1) for o in job if "=" in o)
        out.append(({k: given[k] for k in keys}, h))
    return out


def split_reused(sweeps: list[Sweep], found: dict[str, Path]) -> tuple[list[Sweep], list[Path]]:
    """(the sweeps still to run, regrouped; the reused job directories, sorted)."""
    todo, reused = [], []
    for sw in sweeps:
        left = []
        for job, h in planned_hashes(sw):
            if h in found:
                reused.append(found[h])
            else:
                left.append(job)
        todo += regroup(sw.name, sw.dir, sw.fixed, [k for k, _ in sw.axes], left)
    return todo, sorted(set(reused))
