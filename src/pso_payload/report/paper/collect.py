"""Paper report, collect: the jobs under the sweep directories (core/jobs.py's policy), their Parquet files, and
one row per job.

A duplicate is the same (layout, variant, seed) found twice (the newest is used). The jobs of one table cell
(layout x variant) must share every resolved setting except the seed (summary.json ``config``), else
:class:`ReportInputError` names the keys that differ (core/settings.py).
"""

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ...pipeline.jobdir import CONVERGENCE, OBSTACLES, TRAJECTORY
from ..core.jobs import NEEDED, NotUsed, ReportInputError, read_parquet, rel_path, scan, seed_of, newest
from ..core.settings import check_cells
from ..core.gain_columns import columns_of, names_of
from ..core.style import GAINS, variant_rank

OPTIONAL_TRAJECTORY = ("quad_z_m", "payload_z_m", "clearance_m")
NOT_USED_COLUMNS = ["kind", "layout", "variant", "seed", "path", "reason"]
FLOAT_COLUMNS = ("J", "objective", "J_ref", "J_rel_error", "J_plant_rel_error", "J_time", "barrier_s", "J_floor",
                 "floor_share", "settling_time_s", "min_clearance_m", "max_swing_rad", "final_error_m", "path_length_m",
                 "wall_time_s", "horizon_s", "dt_s", "collision_margin_m", "flight_steps", "pruned_flight_steps",
                 "pruned_evaluations", "evaluations")
SUMMARY_COLUMNS = ("layout", "variant", "seed", "status", "J", "objective", "J_ref", "J_rel_error", "J_plant_rel_error",
                   "status_fine_plant", "J_time",
                   "barrier_s", "J_floor", "floor_share", "settling_time_s", "min_clearance_m", "collision_margin_m",
                   "max_swing_rad", "final_error_m", "path_length_m", "wall_time_s", "evaluations",
                   "pruned_evaluations", "flight_steps", "pruned_flight_steps", "particles", "iterations", "horizon_s",
                   "dt_s", "package_version", "git_commit", "config_hash", "cost", "status_fine_step", "search_space",
                   "gain_lower", "gain_upper")
# column -> summary key, where they differ
FROM_SUMMARY = {"J_ref": "J_fine_step", "J_rel_error": "J_fine_step_rel_error",
                "J_plant_rel_error": "J_fine_plant_rel_error"}


@dataclass
class Job:
    dir: Path
    summary: dict
    convergence: pd.DataFrame | None = None
    trajectory: pd.DataFrame | None = None
    obstacles: pd.DataFrame | None = None

    @property
    def key(self) -> tuple[str, str, int]:
        s = self.summary
        return (str(s.get("layout")), str(s.get("variant")), seed_of(s.get("seed")))


@dataclass
class Inputs:
    roots: list[Path]
    jobs: list[Job] = field(default_factory=list)  # complete, all outputs present, used
    not_used: list[dict] = field(default_factory=list)  # kind, layout, variant, seed, path, reason


def sort_key(key):
    lay, var, seed = key
    return (lay != "paper", lay, variant_rank(var), var, seed)


def discover(roots) -> Inputs:
    """Find every job under ``roots``; sort them into used jobs and the not-used list (no Parquet read yet)."""
    found = scan(roots)
    best, duplicates = newest([Job(d, s) for d, s in found.jobs], lambda j: j.key, "layout, variant and seed")
    inp = Inputs(roots=[Path(r) for r in roots], jobs=[best[k] for k in sorted(best, key=sort_key)],
                 not_used=[n.row(NOT_USED_COLUMNS) for n in found.not_used + duplicates])
    check_cells(inp.jobs)
    return inp


def load(inp: Inputs) -> Inputs:
    """Read the Parquet files of every used job; a job with an unreadable file moves to ``not_used``."""
    used = []
    for job in inp.jobs:
        problems = []
        for name in (CONVERGENCE, TRAJECTORY, OBSTACLES):
            try:
                df = read_parquet(job.dir / name)
            except ReportInputError as exc:
                problems.append(str(exc))
                continue
            if name == CONVERGENCE:
                job.convergence = df[["iteration", "gbest"]]
            elif name == TRAJECTORY:  # plus what Fig. 4's closest approach uses, where the job recorded it
                job.trajectory = df[list(NEEDED[TRAJECTORY]) + [c for c in df.columns if c in OPTIONAL_TRAJECTORY
                                                                 or (c.startswith("link") and c.endswith("_m"))]]
            else:
                job.obstacles = df
        if problems:
            inp.not_used.append(NotUsed("corrupt", job.dir, job.summary, "; ".join(problems)).row(NOT_USED_COLUMNS))
        else:
            used.append(job)
    inp.jobs = used
    return inp


def not_used_frame(inp: Inputs) -> pd.DataFrame:
    """The not-used list as a table; seeds as integers (missing ones empty)."""
    nu = pd.DataFrame(inp.not_used, columns=NOT_USED_COLUMNS)
    seeds = pd.to_numeric(nu["seed"], errors="coerce")
    nu["seed"] = pd.Series([int(x) if pd.notna(x) else None for x in seeds], index=nu.index, dtype=object)
    return nu


def jobs_frame(inp: Inputs) -> pd.DataFrame:
    """One row per used job: the summary's scalars and gains (values exactly as in summary.json).

    ``objective`` is the J the optimiser minimised (core.jobs.summary_dict); ``J_ref``, ``J_rel_error``: J at the
    fine step and its relative error (summary ``J_fine_step``, ``J_fine_step_rel_error``); ``J_plant_rel_error``
    and ``status_fine_plant`` those of the plant alone at 1 ms (``J_fine_plant_rel_error``, ``status_fine_plant``);
    the numerical-error, floor and pruning columns are NaN for jobs that did not record them; ``status_fine_step``
    (the status at 1 ms), ``search_space``, ``gain_lower`` and ``gain_upper`` (the searched box) are None for jobs
    written before those fields (core/delivery.py and core/bounds.py read them with their fallbacks).
    """
    rows = []
    for j in inp.jobs:
        s = j.summary
        row = {c: s.get(FROM_SUMMARY.get(c, c)) for c in SUMMARY_COLUMNS}
        row.update({g: (s.get("gains") or {}).get(g) for g in dict.fromkeys(GAINS + names_of(s))})
        row["gain_names"] = list(names_of(s))
        row["path"] = rel_path(j.dir)
        rows.append(row)
    df = pd.DataFrame(rows)
    for c in (*FLOAT_COLUMNS, *columns_of(df)):
        if c in df:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    return df


def representative(df: pd.DataFrame, layout: str, variant: str) -> int:
    """The median-J seed (lower median for an even count) of one layout and variant."""
    sub = df[(df.layout == layout) & (df.variant == variant)].sort_values(["J", "seed"])
    return int(sub["seed"].iloc[(len(sub) - 1) // 2])
