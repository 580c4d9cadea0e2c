"""Reference optima, collect: the best complete, intact job per layout whose settings are the layout's defaults.

Only the optimiser, its budget and the seed (:data:`SEARCH_KEYS`) may differ from the layout's default config
(composed by ``pipeline.config``); other jobs are skipped and counted in the notes, and so are the jobs that are
not used (core/jobs.py's policy), one line per directory and reason.
"""

from __future__ import annotations

from ...pipeline.best_known import problem
from ..core.jobs import rel_path, scan


def default_settings(layout: str) -> dict:
    """The resolved default config of ``layout`` without the search's own keys (:data:`SEARCH_KEYS`)."""
    from ...pipeline.config import compose, resolved_config

    return problem(resolved_config(compose([f"layout={layout}"])))


def best_runs(sweep_dirs, layouts: list[str]) -> tuple[dict, list[str]]:
    """({layout: the best job with the default settings}, notes) under ``sweep_dirs`` (module docstring)."""
    found = scan(sweep_dirs)
    best: dict[str, dict] = {}
    defaults = {lay: default_settings(lay) for lay in layouts}
    skipped: dict[tuple[str, str], int] = {}
    for n in found.not_used:
        key = (rel_path(n.dir.parent), n.kind)
        skipped[key] = skipped.get(key, 0) + 1
    for job, s in found.jobs:
        J = s["objective"]
        if s.get("layout") not in layouts or J is None:
            continue
        cfg = problem(s.get("config") or {})
        if cfg != defaults[s["layout"]]:
            key = (rel_path(job.parent), "settings other than the defaults")
            skipped[key] = skipped.get(key, 0) + 1
            continue
        cur = best.get(s["layout"])
        if cur is None or J < cur["J"]:
            best[s["layout"]] = {"J": float(J), "variant": s["variant"], "seed": s["seed"], "gains": s["gains"],
                                 "evaluations": s.get("evaluations"), "status": s.get("status"),
                                 "min_clearance_m": s.get("min_clearance_m"), "job": rel_path(job),
                                 "git_commit": s.get("git_commit"), "config": cfg}
    return best, [f"{n} job(s) under {d} not used: {why}" for (d, why), n in sorted(skipped.items())]
