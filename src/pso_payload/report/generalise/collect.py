"""Generalisation report, collect: jobs and their held-out evaluations, read from the job files only.

A job is used when it is complete and intact (core/jobs.py's policy) and its held-out evaluation
(``evaluation.json`` + ``evaluation.parquet``, written by ``python -m pso_payload.evaluate``) is
present and matches it: the table's SHA-256 is the one evaluation.json recorded, and the config
hash and tuned gains recorded there (when present) are the summary's. Everything else is listed
as not used with the reason (core/jobs.py's kinds, ``not evaluated``: no or a stale evaluation, and
``duplicate``: the same layout, variant, K and seed twice, the newest used).

The tuning mode of a job is K = ``train_scenarios`` of its summary (1: per-scenario tuning,
> 1: robust tuning over K scenarios). Two jobs are evaluated on the same held-out scenarios when
their held-out settings agree (:func:`heldout_key`: distribution, M, seeds, noise) **and** their
reference flights (the hand-set and paper gains, flown on every job's scenarios) are identical:
the references are deterministic, so equal reference results show equal scenarios and flight
settings; only such jobs are paired (numbers.py).

**The status counted** (``status_used``) is ``status_fine_step`` (the flight re-flown at dt = 1 ms, written by
evaluations that have it) where that column exists and is set, else ``status`` (older evaluations): a flight is
**delivered** when that status is ``reached`` (at the target, no failure) and a **collision** when it is
``collision``. ``horizon_s`` (the per-scenario horizon), when present, is carried along for the text.

**One leader per report.** The leader a job flew (``planner``, core/planner_names.py: ``paper``, ``all``, ...) is
part of its key, so jobs of two planners are never taken for duplicates; a report of jobs of more than one
planner stops with :class:`ReportInputError` before anything is written (build one report per planner, e.g.
``reports/generalise`` for the paper's leader and ``reports/generalise_all`` for ``planner=all``).
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ...pipeline.evaluate import EVALUATION, EVALUATION_SUMMARY
from ..core.heldout import FINE_STATUS, PLANT_STATUS, status_used
from ..core.jobs import NotUsed, ReportInputError, newest, read_parquet, rel_path, scan
from ..core.planner_names import job_planner

REFERENCES = ("hand_set", "paper_sapso")
REFERENCE_LABEL = {"hand_set": "hand-set gains", "paper_sapso": "paper's SAPSO gains"}
FLIGHT_COLUMNS = ("scenario_seed", "gains", "J", "status", "min_clearance_m")
NOISE = ("position_noise", "attitude_noise", "swing_noise")
NOT_USED_COLUMNS = ["kind", "layout", "variant", "seed", "K", "path", "reason"]
DELIVERED, COLLISION = "reached", "collision"


def mode_name(k: int) -> str:
    """The tuning mode's name for K training scenarios."""
    return "per-scenario (K = 1)" if int(k) == 1 else f"robust (K = {int(k)})"


@dataclass
class Evaluated:
    """One used job: its summary, its evaluation.json and its evaluation.parquet rows."""

    dir: Path
    summary: dict
    evaluation: dict
    flights: pd.DataFrame

    @property
    def layout(self) -> str:
        return str(self.summary["layout"])

    @property
    def variant(self) -> str:
        return str(self.summary["variant"])

    @property
    def seed(self) -> int:
        return int(self.summary["seed"])

    @property
    def planner(self) -> str:
        """The leader the job flew (core/planner_names.py)."""
        return job_planner(self.summary)

    @property
    def K(self) -> int:
        return int(self.summary.get("train_scenarios") or 1)

    @property
    def key(self) -> tuple:
        return (self.layout, self.planner, self.variant, self.K, self.seed)

    def rows(self, who: str) -> pd.DataFrame:
        """This job's flights of one gain vector (tuned, hand_set, paper_sapso), by scenario seed."""
        return self.flights[self.flights.gains == who].sort_values("scenario_seed").reset_index(drop=True)

    @property
    def train_J(self) -> list[float]:
        """J on each training scenario (K = 1: the objective itself)."""
        tj = self.summary.get("train_J")
        if tj:
            return [float(x) for x in tj]
        return [float(self.summary["objective"])]


def heldout_key(ev: dict) -> str:
    """The held-out settings that define a job's held-out scenarios (as a comparable string)."""
    sc = ev.get("scenario") or {}
    return json.dumps({"distribution": ev.get("distribution"), "M": ev.get("held_out"),
                       "seeds": ev.get("held_out_seeds"), **{k: sc.get(k) for k in NOISE}}, sort_keys=True)


def same_scenarios(a: Evaluated, b: Evaluated) -> bool:
    """Whether two jobs flew the same held-out scenarios (settings equal and reference flights identical)."""
    if a.layout != b.layout or heldout_key(a.evaluation) != heldout_key(b.evaluation):
        return False
    for who in REFERENCES:
        ra, rb = a.rows(who), b.rows(who)
        if len(ra) != len(rb) or not (np.array_equal(ra.scenario_seed, rb.scenario_seed)
                                      and np.array_equal(ra.J.to_numpy(float), rb.J.to_numpy(float))
                                      and list(ra.status) == list(rb.status)):
            return False
    return True


def _evaluation(d: Path, s: dict) -> tuple[dict | None, pd.DataFrame | None, str]:
    """(evaluation.json, tuned/reference rows, "") of a job, or (None, None, why it cannot be used)."""
    ej, ep = d / EVALUATION_SUMMARY, d / EVALUATION
    if not ej.is_file() or not ep.is_file():
        missing = " and ".join(n for n, p in ((EVALUATION_SUMMARY, ej), (EVALUATION, ep)) if not p.is_file())
        return None, None, f"no held-out evaluation ({missing} missing; run python -m pso_payload.evaluate)"
    try:
        ev = json.loads(ej.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReportInputError(f"{ej}: unreadable evaluation summary ({type(exc).__name__}: {exc})") from None
    if not isinstance(ev, dict) or not {"held_out", "evaluation_sha256", "tuned"} <= ev.keys():
        raise ReportInputError(f"{ej}: not an evaluation summary (needs held_out, evaluation_sha256, tuned)")
    if hashlib.sha256(ep.read_bytes()).hexdigest() != ev["evaluation_sha256"]:
        return None, None, f"stale evaluation: {EVALUATION} is not the table {EVALUATION_SUMMARY} describes (SHA-256)"
    if ev.get("config_hash") not in (None, s.get("config_hash")):
        return None, None, "stale evaluation: evaluated for another config hash than the job's summary"
    if ev.get("tuned_gains") not in (None, s.get("gains")):
        return None, None, "stale evaluation: evaluated other gains than the job's summary"
    flights = read_parquet(ep)
    if hashlib.sha256(ep.read_bytes()).hexdigest() != ev["evaluation_sha256"]:  # replaced while read: a newer one
        return None, None, f"stale evaluation: {EVALUATION} was replaced while it was read (rerun the report)"
    flights["status_used"] = status_used(flights) if "status" in flights.columns else None
    missing = [c for c in FLIGHT_COLUMNS if c not in flights.columns]
    if missing:
        raise ReportInputError(f"{ep}: missing columns {missing}")
    m = int(ev["held_out"])
    counts = flights.gains.value_counts()
    if any(int(counts.get(w, 0)) != m for w in ("tuned", *REFERENCES)):
        raise ReportInputError(f"{ep}: expected {m} rows for each of tuned, {', '.join(REFERENCES)}; "
                               f"got {dict(counts)}")
    return ev, flights, ""


def find_jobs(roots) -> tuple[list[Evaluated], list[dict]]:
    """(used jobs, not-used rows) under ``roots`` (module docstring). Unreadable files raise ReportInputError."""
    found = scan(roots)
    not_used, evaluated = list(found.not_used), []
    for d, s in found.jobs:
        ev, flights, why = _evaluation(d, s)
        if ev is None:
            not_used.append(NotUsed("not evaluated", d, s, why))
        else:
            evaluated.append(Evaluated(d, s, ev, flights))
    best, duplicates = newest(evaluated, lambda j: j.key, "layout, planner, variant, K and seed")
    planners = Counter(j.planner for j in best.values())
    if len(planners) > 1:
        raise ReportInputError("jobs of more than one planner under " + ", ".join(map(str, roots)) + " ("
                               + ", ".join(f"{p}: {n} jobs" for p, n in sorted(planners.items()))
                               + "): one planner per generalisation report; build one report per planner's sweep")
    return [best[k] for k in sorted(best)], [n.row(NOT_USED_COLUMNS, K="train_scenarios")
                                             for n in not_used + duplicates]


def flights_frame(jobs: list[Evaluated]) -> pd.DataFrame:
    """Every held-out flight of the used jobs: layout, variant, K, mode, seed, scenario_seed, gains, J, status, ..."""
    parts = []
    for j in jobs:
        extra = (c for c in ("horizon_s", FINE_STATUS, PLANT_STATUS) if c in j.flights)
        f = j.flights[[*FLIGHT_COLUMNS, "status_used", *extra]].copy()
        f.insert(0, "seed", j.seed)
        f.insert(0, "K", j.K)
        f.insert(0, "variant", j.variant)
        f.insert(0, "layout", j.layout)
        f["path"] = rel_path(j.dir)
        parts.append(f)
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def jobs_frame(jobs: list[Evaluated]) -> pd.DataFrame:
    """One row per used job: its training numbers (summary.json) and held-out numbers (evaluation.parquet)."""
    rows = []
    for j in jobs:
        t = j.rows("tuned")
        st = t.status_used.to_numpy(str)
        m = len(t)
        s = j.summary
        rows.append({"layout": j.layout, "planner": j.planner, "variant": j.variant, "K": j.K, "mode": mode_name(j.K),
                     "seed": j.seed,
                     "train_objective": float(s["objective"]),
                     "train_J_median": float(np.median(j.train_J)), "train_status": ",".join(
                         s.get("train_status") or [str(s.get("status"))]),
                     "held_out": m, "J_median": float(np.median(t.J)) if m else np.nan,
                     "J_q25": float(np.percentile(t.J, 25)) if m else np.nan,
                     "J_q75": float(np.percentile(t.J, 75)) if m else np.nan,
                     "delivered": int(np.sum(st == DELIVERED)), "delivery_rate": float(np.mean(st == DELIVERED)),
                     "collisions": int(np.sum(st == COLLISION)), "collision_rate": float(np.mean(st == COLLISION)),
                     "status_column": FINE_STATUS if FINE_STATUS in j.flights.columns else "status",
                     "particles": s.get("particles"),
                     "iterations": s.get("iterations"), "git_commit": s.get("git_commit"),
                     "config_hash": s.get("config_hash"), "path": rel_path(j.dir)})
    return pd.DataFrame(rows)
