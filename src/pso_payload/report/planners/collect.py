"""Planners report, collect: jobs, their planner and their held-out evaluation, from the job files only.

A job is used when it is complete (core/jobs.py's policy) and its ``evaluation.json`` / ``evaluation.parquet``
(``python -m pso_payload.evaluate``) exist and match it (the table's SHA-256, the config hash); else it is
listed as not used with the reason. The planner's name comes from the job's resolved config
(core/planner_names.py: ``paper``, ``all``, the options joined by ``+``, ``_tuned`` when the job tuned planner
parameters beside the six gains, e.g. ``cbf_tuned``), whose tuned values (summary ``gains``) become the flights'
columns ``tuned:<name>``. The counted status (core/heldout.py) is ``status_fine_step``
(the flight at dt = 1 ms) where present, else ``status``; a flight is delivered when it is ``reached``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pandas as pd

from ...pipeline.evaluate import EVALUATION, EVALUATION_SUMMARY
from ..core.gain_columns import names_of, tuned_of
from ..core.heldout import flown_by, status_used
from ..core.jobs import NotUsed, ReportInputError, newest, read_parquet, rel_path, scan
from ..core.planner_names import job_planner

ORDER = ("paper", "whole_body", "cbf", "zv", "all", "cbf_tuned", "all_tuned")  # the ablation's planners, paper's first
TUNED = "tuned:"  # prefix of the flights' columns holding a job's tuned planner parameters
NOT_USED_COLUMNS = ["kind", "layout", "variant", "seed", "path", "reason"]


def _evaluation(d: Path, s: dict):
    ej, ep = d / EVALUATION_SUMMARY, d / EVALUATION
    if not ej.is_file() or not ep.is_file():
        return None, None, "no held-out evaluation (run python -m pso_payload.evaluate)"
    try:
        ev = json.loads(ej.read_text())
    except (OSError, ValueError) as exc:
        raise ReportInputError(f"{ej}: unreadable evaluation summary ({exc})") from None
    if hashlib.sha256(ep.read_bytes()).hexdigest() != ev.get("evaluation_sha256"):
        return None, None, "stale evaluation (SHA-256 of evaluation.parquet)"
    if ev.get("config_hash") not in (None, s.get("config_hash")):
        return None, None, "stale evaluation: another config hash than the job's"
    return read_parquet(ep), flown_by(ev), ""


def find_flights(roots) -> tuple[pd.DataFrame, list[dict]]:
    """(every tuned held-out flight of the used jobs with layout, planner, seed, path; the not-used rows)."""
    found = scan(roots)
    not_used, jobs = list(found.not_used), []
    for d, s in found.jobs:
        flights, commit, why = _evaluation(d, s)
        if flights is None:
            not_used.append(NotUsed("not evaluated", d, s, why))
            continue
        planner = job_planner(s)
        jobs.append(_Job(d, s, planner, flights.assign(evaluation_commit=commit)))
    best, dup = newest(jobs, lambda j: (j.summary["layout"], j.planner, int(j.summary["seed"])),
                       "layout, planner and seed")
    parts = []
    for j in best.values():
        f = j.flights[j.flights.gains == "tuned"].copy()
        f["status_used"] = status_used(f)
        f.insert(0, "seed", int(j.summary["seed"]))
        f.insert(0, "planner", j.planner)
        f.insert(0, "layout", str(j.summary["layout"]))
        f["path"] = rel_path(j.dir)
        for key in PROVENANCE:  # per job, for the report's provenance block
            f[key] = str(j.summary.get(key))
        for name in tuned_of(names_of(j.summary)):
            f[TUNED + name] = float(j.summary["gains"][name])
        parts.append(f)
    frame = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    return frame, [n.row(NOT_USED_COLUMNS) for n in not_used + dup]


PROVENANCE = ("git_commit", "package_version", "particles", "iterations", "train_scenarios")


class _Job:
    def __init__(self, d, summary, planner, flights):
        self.dir, self.summary, self.planner, self.flights = d, summary, planner, flights
