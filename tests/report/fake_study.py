"""A fake paper study written by hand (no flight): complete job directories by the rules of pipeline/jobdir.py,
with every file the paper report reads (summary.json, convergence, trajectory and obstacles Parquet files).

:func:`fake_study` writes one job per (layout, variant, seed) from a ``spec``: {(layout, variant): [per seed a dict of
summary values]}; each value dict needs ``objective`` (the convergence curve ends there) and may set ``status``,
``status_fine_step``, ``J_fine_step_rel_error``, ``gains``, ``search_space``, ``gain_lower``, ``gain_upper`` and any
other summary key."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pso_payload.pipeline import jobdir as jd
from pso_payload.pipeline import jobfiles as jf
from pso_payload.sim.gains import GAIN_NAMES

ITERATIONS = 5


def _trajectory(final_error: float, t_end: float = 20.0) -> dict:
    t = np.linspace(0.0, t_end, 41)
    s = 1.0 - np.exp(-t / 4.0)
    start, target = np.array([0.0, 0.0, 1.0]), np.array([10.0, 5.0, 2.0])
    pay = start + (target - start - final_error) * s[:, None]
    quad = pay + np.array([0.0, 0.0, 1.5])
    cols = {"t_s": t, "quad_x_m": quad[:, 0], "quad_y_m": quad[:, 1], "quad_z_m": quad[:, 2],
            "payload_x_m": pay[:, 0], "payload_y_m": pay[:, 1], "payload_z_m": pay[:, 2]}
    for who, p, off in (("payload", pay, 0.0), ("quad", quad, 1.5)):
        err = target + np.array([0.0, 0.0, off]) - p
        for k, a in enumerate("xyz"):
            cols[f"{who}_err_{a}_m"] = err[:, k]
    return cols


def _obstacles() -> dict:
    return {"kind": np.array(["cylinder", "box"], dtype=object), "cx_m": np.array([5.0, 3.0]),
            "cy_m": np.array([2.0, 4.0]), "hx_m": np.array([0.0, 0.5]), "hy_m": np.array([0.0, 0.5]),
            "r_m": np.array([0.5, 0.0]), "vx_m_s": np.zeros(2), "vy_m_s": np.zeros(2),
            "moving": np.array([False, False])}


def write_job(d: Path, summary: dict) -> Path:
    """A complete job in ``d``: the summary (defaults below, then ``summary``) and its four outputs, sealed."""
    J = float(summary["objective"])
    s = {"version": 2, "complete": True, "status": "reached", "J": J, "best_fitness": J, "objective": J,
         "J_fine_step": J, "J_fine_step_rel_error": 1e-4, "fine_step_s": 0.001, "gains": {g: 0.1 for g in GAIN_NAMES},
         "settling_time_s": 30.0, "min_clearance_m": 0.8, "collision_margin_m": 0.3, "max_swing_rad": 0.3,
         "final_error_m": 0.05, "path_length_m": 12.0, "wall_time_s": 1.0, "evaluations": 50, "particles": 10,
         "iterations": ITERATIONS, "dt_s": 0.01, "horizon_s": 60.0, "cost": "delivery", "git_commit": "abc",
         "package_version": "0", "J_time": J, "J_floor": 0.5 * J, "floor_share": 0.5, "pruned_evaluations": 0,
         "flight_steps": 1000, "pruned_flight_steps": 0, "train_scenarios": 1, **summary}
    if "J" not in summary:
        s["J"] = J
    s["best_fitness"] = s["objective"] = J
    if s["status"] != "reached" and "settling_time_s" not in summary:
        s["settling_time_s"] = None
    d.mkdir(parents=True, exist_ok=True)
    jf.write_json(d / jd.SUMMARY, s)
    curve = J * (1.0 + np.linspace(1.0, 0.0, ITERATIONS) ** 2)
    jf.write_table(d / jd.CONVERGENCE, jf.table({"iteration": np.arange(ITERATIONS), "gbest": curve}))
    jf.write_table(d / jd.TRAJECTORY, jf.table(_trajectory(float(s["final_error_m"]))))
    jf.write_table(d / jd.OBSTACLES, jf.table(_obstacles()))
    jf.write_table(d / jd.PARTICLES, jf.table({"iteration": np.zeros(1), "fitness": np.array([J])}))
    jf.write_manifest(d, [jd.SUMMARY, *jd.OUTPUTS], s.get("config_hash"))
    return d


def fake_study(root: Path, spec: dict) -> Path:
    """Every job of ``spec`` ({(layout, variant): [summary values per seed]}) under ``root``; returns ``root``."""
    for (layout, variant), runs in spec.items():
        for seed, values in enumerate(runs):
            write_job(root / f"{layout},{variant},seed={seed}", {"layout": layout, "variant": variant, "seed": seed,
                                                                 **values})
    return root
