"""Budget study, collect: the complete jobs with their global-best curve (core/jobs.py's policy; the study reads
``summary.json`` and ``convergence.parquet`` only)."""

from __future__ import annotations

from ...pipeline.jobdir import CONVERGENCE
from ..core.jobs import read_parquet, rel_path, scan

NOT_USED_COLUMNS = ["layout", "variant", "seed", "particles", "iterations", "path", "reason"]


def find_jobs(roots) -> tuple[list[dict], list[dict]]:
    """(complete jobs with their gbest curve, not-used rows) under ``roots``; unreadable Parquet raises."""
    found = scan(roots)
    jobs = []
    for d, s in found.jobs:
        conv = read_parquet(d / CONVERGENCE, ["iteration", "gbest"]).sort_values("iteration")
        jobs.append({"layout": s.get("layout"), "variant": s.get("variant"), "seed": int(s["seed"]),
                     "particles": int(s["particles"]), "iterations": int(s["iterations"]), "path": rel_path(d),
                     "gbest": conv["gbest"].to_numpy(float), "git_commit": s.get("git_commit")})
    return jobs, [n.row(NOT_USED_COLUMNS) for n in found.not_used]
