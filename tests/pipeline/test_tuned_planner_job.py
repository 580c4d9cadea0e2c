"""planner.tune through the pipeline (issue 20 item 2, docs/model.md §16.5): config errors before anything runs;
a classic-PSO job at 6 x 3 with planner=cbf_tuned writes 8-column gains, summary gain_names, its held-out
evaluation flies the tuned CBF parameters, and the paper and planners reports show them."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.pipeline.evaluate import EVALUATION, evaluate_job, job_spec
from pso_payload.pipeline.jobdir import HYDRA_CONFIG, PARTICLES, SUMMARY, read_summary
from pso_payload.sim.gains import GAIN_NAMES
from pso_payload.sim.tuned import TUNABLE

QUICK = ["experiment=quick", "job.progress=false", "variant=classic"]
EIGHT = [*GAIN_NAMES, "cbf_gamma", "cbf_margin"]


@pytest.mark.parametrize("overrides, bad", [
    (["planner.tune=[cbf_gamma]"], "planner.cbf is false"),  # the option is off (planner=default)
    (["planner=cbf", "planner.tune=[rho0]"], "unknown parameter 'rho0'"),
    (["planner=cbf", "planner.tune=[cbf_margin,cbf_margin]"], "twice"),
    (["planner=cbf_tuned", "planner.cbf_gamma_bounds=[0.1,100]"], "planner.cbf_gamma_bounds"),
])
def test_bad_planner_tune_fails_in_build_naming_the_key_and_the_allowed_values(overrides, bad):
    with pytest.raises(C.ConfigError) as e:
        C.build(C.compose(overrides))
    msg = str(e.value)
    assert bad in msg and "planner." in msg
    if "tune" in overrides[-1]:
        assert "planner.tune" in msg and all(n in msg for n in TUNABLE)


@pytest.mark.parametrize("override", ["planner.tune=[cbf_gamma]", "planner.tune=[foo]"])
def test_bad_planner_tune_exits_2_before_anything_runs(tmp_path, override):
    p = subprocess.run([sys.executable, "-m", "pso_payload.run", override, "job.record=false"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert "planner.tune" in p.stderr and "cbf_gamma" in p.stderr and "cbf_margin" in p.stderr
    assert not (tmp_path / "outputs").exists()


def test_the_default_planner_tunes_the_six_gains_only():
    spec = C.build(C.compose([]))
    assert spec.planner.tune == () and spec.space.dims == 6
    spec = C.build(C.compose(["planner=cbf_tuned"]))
    assert spec.planner.tune == ("cbf_gamma", "cbf_margin") and spec.space.dims == 8
    assert spec.space.lower[6:] == (0.05, 0.01) and spec.space.upper[6:] == (50.0, 2.0)


@pytest.fixture(scope="module")
def tuned_job(tmp_path_factory):
    d = tmp_path_factory.mktemp("cbf_tuned") / "job"
    cfg = C.compose([*QUICK, "planner=cbf_tuned", "job.record=true"])

    def prepare(out):  # the job's resolved config, as the Hydra task writes it (the evaluation rebuilds the job from it)
        (out / ".hydra").mkdir(exist_ok=True)
        OmegaConf.save(cfg, out / HYDRA_CONFIG)

    s = J.run_job(cfg, d, prepare=prepare)
    assert s.complete, s.error
    return d


def test_a_cbf_tuned_job_writes_eight_gain_columns_and_their_names(tuned_job):
    s = read_summary(tuned_job)
    assert s.gain_names == EIGHT and list(s.gains) == EIGHT
    assert len(s.gain_lower) == 8 and s.gain_lower[6:] == [0.05, 0.01] and s.gain_upper[6:] == [50.0, 2.0]
    parts = pd.read_parquet(tuned_job / PARTICLES)
    assert [c for c in parts.columns if c not in ("iteration", "particle", "fitness", "pruned")] == EIGHT
    assert len(parts) == 6 * 3
    lo, hi = np.array(s.gain_lower), np.array(s.gain_upper)
    assert np.all(parts[EIGHT].to_numpy() >= lo) and np.all(parts[EIGHT].to_numpy() <= hi)
    assert parts.cbf_gamma.nunique() > 1 and parts.cbf_margin.nunique() > 1  # searched, not fixed
    raw = json.loads((tuned_job / SUMMARY).read_text())
    assert raw["gain_names"] == EIGHT


def test_the_held_out_evaluation_flies_the_tuned_parameters(tuned_job):
    from pso_payload.sim.closed_loop import simulate
    from pso_payload.sim.scenario_draws import held_out

    evaluate_job(tuned_job, 2)
    flights = pd.read_parquet(tuned_job / EVALUATION)
    s = read_summary(tuned_job)
    spec = job_spec(tuned_job, s)
    cfg = dataclasses.replace(spec.scenario_config, distribution="family")
    scen = held_out(spec.layout, cfg, spec.vehicle, 2, spec.layout_seed, spec.layout_overrides)
    fixed = dataclasses.replace(spec.planner, tune=(), cbf_gamma=s.gains["cbf_gamma"], cbf_margin=s.gains["cbf_margin"])
    setup = dataclasses.replace(spec.setup(), planner=fixed)
    six = np.array([[s.gains[g] for g in GAIN_NAMES]])
    want = simulate(scen, six, setup=setup, gain_bounds=(1e-4, 10.0))
    got = flights[flights.gains == "tuned"].sort_values("scenario_seed").J.to_numpy()
    assert np.array_equal(got, np.atleast_2d(want.J)[:, 0])  # bitwise: the same flights


def test_the_reports_show_the_tuned_parameters(tuned_job, tmp_path):
    from pso_payload.report.paper.build import build_report
    from pso_payload.report.planners.build import build_planners_report

    if not (tuned_job / EVALUATION).is_file():
        evaluate_job(tuned_job, 2)
    build_report([tuned_job], tmp_path / "paper")
    gains = (tmp_path / "paper" / "gains.md").read_text()
    bounds = (tmp_path / "paper" / "bounds.md").read_text()
    assert "cbf_gamma" in gains and "cbf_margin" in gains
    assert "log [0.05, 50] (cbf_gamma)" in bounds and "log [0.01, 2] (cbf_margin)" in bounds
    build_planners_report([tuned_job], tmp_path / "planners", figures=False)
    rows = pd.read_csv(tmp_path / "planners" / "planners.csv")
    s = read_summary(tuned_job)
    assert list(rows.planner) == ["cbf_tuned"]
    assert rows.cbf_gamma_median.item() == pytest.approx(s.gains["cbf_gamma"])
    assert "cbf_margin" in (tmp_path / "planners" / "planners.md").read_text()
