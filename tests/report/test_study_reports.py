"""The reference-optima and leader-limit reports (python -m pso_payload.report.reference / .leader_limits) on
small synthetic sweeps: what they pick, what they write, what they refuse. Byte identity with the reports the
pipeline scripts wrote before: benchmarks/report_identity.py."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from pso_payload.pipeline import jobdir as jd
from pso_payload.pipeline import jobfiles as jf
from pso_payload.report.core.lines import unwrap_markdown
from pso_payload.report.leader_limits.build import main as leader_limits
from pso_payload.report.reference.build import main as reference
from pso_payload.report.reference.collect import default_settings
from pso_payload.sim.gains import GAIN_NAMES


def job(d, J: float, hydra: dict, **summary) -> None:
    """A complete job by jobdir's rules: summary, the four outputs (convergence ends at J), .hydra/config.yaml."""
    (d / jd.HYDRA_DIR).mkdir(parents=True)
    (d / jd.HYDRA_CONFIG).write_text(OmegaConf.to_yaml(OmegaConf.create(hydra)))
    s = {"variant": "de", "seed": 0, "layout": "paper", "complete": True, "status": "reached",
         "gains": {g: 0.1 for g in GAIN_NAMES}, "J": J, "objective": J, "evaluations": 100, "min_clearance_m": 0.8,
         "max_swing_rad": 0.5, "settling_time_s": 30.0, "git_commit": "abc", **summary}
    jf.write_json(d / jd.SUMMARY, s)
    jf.write_table(d / jd.CONVERGENCE, jf.table({"iteration": np.arange(2), "gbest": np.array([2 * J, J])}))
    for name in (jd.TRAJECTORY, jd.PARTICLES, jd.OBSTACLES):
        jf.write_table(d / name, jf.table({"t_s": np.zeros(1)}))
    jf.write_manifest(d, [jd.SUMMARY, *jd.OUTPUTS, jd.HYDRA_CONFIG], None)


def test_reference_picks_the_best_job_with_the_default_settings(tmp_path):
    defaults = {**default_settings("paper"), "variant": {"name": "de"}, "pso": {"particles": 10}, "seed": 0}
    job(tmp_path / "ref" / "de", 100.0, {}, config=defaults)
    job(tmp_path / "ref" / "cmaes", 90.0, {}, variant="cmaes", config={**defaults, "variant": {"name": "cmaes"}})
    other = {**defaults, "sim": {**defaults["sim"], "dt": 0.005}}
    job(tmp_path / "also" / "odd", 50.0, {}, config=other)  # lower, but another problem: not used, counted
    (tmp_path / "ref" / "killed" / jd.HYDRA_DIR).mkdir(parents=True)  # not used: counted too
    out = tmp_path / "reports" / "reference"
    assert reference([str(tmp_path / "ref"), "--also", str(tmp_path / "also"), "--layouts", "paper", "--factor", "2",
                      "--out", str(out), "--command", "python pipelines/reference.py", "--no-sensitivity"]) == 0
    best = json.loads((out / "best_known.json").read_text())
    assert best["command"] == "python pipelines/reference.py"
    assert best["layouts"]["paper"]["J"] == 90.0 and best["layouts"]["paper"]["variant"] == "cmaes"
    # the problem's settings travel with J* (no optimiser, budget or seed), so a fresh clone can check them
    assert best["layouts"]["paper"]["config"] == default_settings("paper")
    readme = unwrap_markdown((out / "README.md").read_text())
    assert "at 2 x the paper's 5,000 evaluations" in readme and f"under {tmp_path / 'also'} (`--also`)" in readme
    assert "| paper | 90.0 | cmaes seed 0 | 100 | reached | 0.8 |" in readme
    assert "(report rebuilt with --skip-sweep)" in readme
    assert "1 job(s) under" in readme and "not used: settings other than the defaults" in readme
    assert "not used: missing" in readme
    assert reference([str(tmp_path / "ref"), "--layouts", "paper,dense", "--out", str(out)]) == 1  # no dense job
    assert reference([str(tmp_path / "ref"), "--layouts", "paper", "--out", str(out)]) == 2  # no buildable config
    assert reference([str(tmp_path / "gone"), "--out", str(out)]) == 2
    assert json.loads((out / "best_known.json").read_text()) == best  # a refused build leaves the report


def test_leader_limits_tables_the_speed_limits_and_the_feedback(tmp_path):
    sweep = tmp_path / "leader_limits"
    for v, swing in ((2.0, 0.5), (3.0, 0.6), (4.0, 1.0)):
        for seed in (0, 1):
            job(sweep / f"v={v},seed={seed}", 1000.0 / v + seed, {"planner": {"v_max": v}}, seed=seed,
                J_time=900.0 / v, J_floor=600.0 / v, floor_share=0.9 - 0.1 * v, max_swing_rad=swing)
    for fb, J in (("vehicle", 90.0), ("leader", 100.0)):
        job(tmp_path / "leader_limits_feedback" / fb, J, {"planner": {"feedback": fb}})
    out = tmp_path / "report"
    assert leader_limits([str(sweep), "--out", str(out), "--command", "python pipelines/leader_limits.py"]) == 0
    readme = (out / "README.md").read_text()
    assert "Built by `python pipelines/leader_limits.py`" in readme
    assert "| 2 | 500 | 300 | 0.70 | 28.6 | 0.80 | 30.0 | reached 2 |" in readme
    assert "falls from 0.70 at 2 m/s to 0.50 at 4 m/s" in readme
    assert "The fastest limit whose optimum swings no more than the tolerated 40 deg (sim.swing_limit) is 3 m/s." in readme
    assert "Median best J: vehicle feedback 90, leader feedback 100 (-10.0 %)." in readme and readme.endswith(" %).\n")
    assert len(pd.read_csv(out / "leader_limits.csv")) == 6 and len(pd.read_csv(out / "planner_feedback.csv")) == 2
    alone = tmp_path / "alone"
    assert leader_limits([str(sweep), "--feedback", str(tmp_path / "none"), "--out", str(alone)]) == 2
    assert leader_limits([str(tmp_path / "leader_limits_feedback"), "--out", str(alone), "--feedback",
                          str(tmp_path / "leader_limits_feedback")]) != 0  # no speed-limit job there
