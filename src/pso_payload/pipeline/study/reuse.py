"""Reuse of identical jobs: a planned job whose config hash a complete, intact job elsewhere has is read, not run.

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


def planned_hashes(sweep: Sweep) -> list[tuple[dict[str, str], str | None]]:
    """(job overrides on the sweep's axes, config hash) of every job of ``sweep``, from ``run.plan``."""
    from ..config import ConfigError
    from ..run import parse_args, plan

    try:
        p = plan(parse_args(["-m", *sweep.overrides()]))
    except ConfigError as exc:
        raise StudyError(f"sweep {sweep.name}: {exc}") from None
    keys = [k for k, _ in sweep.axes]
    out = []
    for job, h in zip(p.jobs, p.hashes):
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
