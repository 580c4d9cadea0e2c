"""Leader-limit study, collect: one row per complete, intact job (core/jobs.py's policy) of the speed-limit sweep
and of the planner-feedback sweep, with the setting each varied (from the job's ``.hydra/config.yaml``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...pipeline.jobdir import HYDRA_CONFIG
from ..core.jobs import ReportInputError, scan


def launched(d: Path, key: str):
    """A setting of the config the job was launched with (``planner.v_max``, ``planner.feedback``)."""
    from omegaconf import OmegaConf

    value = OmegaConf.select(OmegaConf.load(d / HYDRA_CONFIG), key)
    if value is None:
        raise ReportInputError(f"{d / HYDRA_CONFIG}: no {key} (not a job of this sweep?)")
    return value


def counted_status(summary: dict) -> str:
    """The final flight's status as the rates count it: ``status_fine_step`` if recorded, else ``status``."""
    fine = summary.get("status_fine_step")
    return fine if isinstance(fine, str) and fine else str(summary.get("status"))


def limit_rows(sweep: Path) -> list[dict]:
    """Per job of the speed-limit sweep: v_max, seed, J, its speed floor, swing, clearance, settling, status."""
    out = [{"v_max": float(launched(d, "planner.v_max")), "seed": s["seed"], "J": s["objective"],
            "J_time": s.get("J_time"), "J_floor": s.get("J_floor"), "floor_share": s.get("floor_share"),
            "status": s["status"], "counted_status": counted_status(s), "max_swing_deg": np.degrees(s["max_swing_rad"]),
            "min_clearance_m": s["min_clearance_m"], "settling_time_s": s["settling_time_s"],
            "git_commit": s.get("git_commit")}
           for d, s in scan([sweep]).jobs]
    return sorted(out, key=lambda r: (r["v_max"], r["seed"]))


def feedback_rows(sweep: Path) -> list[dict]:
    """Per job of the planner-feedback sweep: feedback (vehicle or leader), seed, J, status, clearance, swing."""
    return [{"feedback": str(launched(d, "planner.feedback")), "seed": s["seed"], "J": s["objective"],
             "status": s["status"], "min_clearance_m": s["min_clearance_m"],
             "max_swing_deg": np.degrees(s["max_swing_rad"]), "settling_time_s": s["settling_time_s"],
             "git_commit": s.get("git_commit")}
            for d, s in scan([sweep]).jobs]
