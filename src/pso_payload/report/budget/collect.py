"""Budget study, collect: the complete jobs with their global-best curve (core/jobs.py's policy; the study reads
``summary.json`` and ``convergence.parquet`` only) and the status of their final flight: ``status_fine_step``
(re-flown at dt = 1 ms) where the job recorded one, else ``status``."""

from __future__ import annotations

from ...pipeline.jobdir import CONVERGENCE
from ..core.jobs import read_parquet, rel_path, scan

NOT_USED_COLUMNS = ["layout", "variant", "seed", "particles", "iterations", "path", "reason"]


def counted_status(summary: dict) -> str | None:
    """The final flight's status as the rates count it: ``status_fine_step`` if recorded, else ``status``."""
    fine = summary.get("status_fine_step")
    return fine if isinstance(fine, str) and fine else summary.get("status")


def find_jobs(roots) -> tuple[list[dict], list[dict]]:
    """(complete jobs with their gbest curve, not-used rows) under ``roots``; unreadable Parquet raises."""
    found = scan(roots)
    jobs = []
    for d, s in found.jobs:
        conv = read_parquet(d / CONVERGENCE, ["iteration", "gbest"]).sort_values("iteration")
        jobs.append({"layout": s.get("layout"), "variant": s.get("variant"), "seed": int(s["seed"]),
                     "particles": int(s["particles"]), "iterations": int(s["iterations"]), "path": rel_path(d),
                     "gbest": conv["gbest"].to_numpy(float), "git_commit": s.get("git_commit"),
                     "status": counted_status(s)})
    return jobs, [n.row(NOT_USED_COLUMNS) for n in found.not_used]
