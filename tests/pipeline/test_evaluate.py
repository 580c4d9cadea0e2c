"""Held-out evaluation stage (pipeline/evaluate.py): statistics, the table against a direct re-flight, CLI."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from pso_payload.pipeline import evaluate as ev
from pso_payload.pipeline.jobdir import read_summary
from pso_payload.pipeline.recording import verify_recording
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.scenario_draws import HELD_OUT_BASE, held_out, training_seeds
from pso_payload.sim.gains import GAIN_NAMES


def test_wilson_interval_known_values():
    # reference values (Wilson 1927 score interval, z = 1.96)
    lo, hi = ev.wilson(5, 20)
    assert lo == pytest.approx(0.1119, abs=1e-4) and hi == pytest.approx(0.4687, abs=1e-4)
    lo, hi = ev.wilson(0, 20)
    assert lo == 0.0 and hi == pytest.approx(0.1611, abs=1e-4)
    lo, hi = ev.wilson(100, 100)
    assert hi == 1.0 and lo == pytest.approx(0.9630, abs=1e-4)
    assert all(np.isnan(ev.wilson(0, 0)))
    for k in range(0, 31):  # the interval contains the point estimate and narrows with n
        lo, hi = ev.wilson(k, 30)
        assert lo <= k / 30 <= hi
    assert np.diff(ev.wilson(30, 100)) > np.diff(ev.wilson(300, 1000))


def test_statistics_on_synthetic_data():
    J = np.arange(1.0, 11.0)
    status = ["reached"] * 6 + ["collision"] * 3 + ["timeout"]
    s = ev.statistics(J, status, clearance=np.linspace(0.5, 1.4, 10))
    assert s["n"] == 10 and s["J_median"] == 5.5 and s["J_q25"] == 3.25 and s["J_q75"] == 7.75
    assert s["collision_probability"] == 0.3 and s["success_rate"] == 0.6
    assert s["collision_ci95"] == list(ev.wilson(3, 10)) and s["success_ci95"] == list(ev.wilson(6, 10))
    assert s["statuses"] == {"collision": 3, "reached": 6, "timeout": 1}
    assert s["min_clearance_m_median"] == pytest.approx(0.95)
    prod = ["reached"] * 5 + ["timeout"] + ["collision"] * 3 + ["timeout"]  # one flight reached only at 1 ms
    s = ev.statistics(J, status, status_production=prod)
    assert s["success_rate"] == 0.6 and s["status_changed_at_fine_step"] == 1
    assert s["statuses_production_dt"] == {"collision": 3, "reached": 5, "timeout": 2}


@pytest.fixture(scope="module")
def robust_job(tmp_path_factory):
    d = tmp_path_factory.mktemp("robust") / "job"
    p = subprocess.run([sys.executable, "-m", "pso_payload.run", "experiment=quick", "scenario=robust",
                        "scenario.train=2", "job.progress=false", "job.record=false", f"hydra.run.dir={d}"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return d


def test_evaluation_table_equals_a_direct_reflight(robust_job):
    out = ev.evaluate_job(robust_job, m=4, record=True)
    table = pd.read_parquet(robust_job / ev.EVALUATION)
    summary = read_summary(robust_job)
    spec = ev.job_spec(robust_job, summary)
    assert summary.train_scenarios == 2 and out["held_out"] == 4
    import dataclasses

    scenarios = held_out(spec.layout, dataclasses.replace(spec.scenario_config, distribution="family"), spec.vehicle, 4)
    seeds = [s.seed for s in scenarios]
    assert seeds == list(range(HELD_OUT_BASE, HELD_OUT_BASE + 4))
    assert not set(seeds) & set(training_seeds(spec.seed, 2).tolist())  # held-out != training
    gains = np.array([[summary.gains[g] for g in GAIN_NAMES]])
    direct = simulate(scenarios, gains, setup=spec.setup(), gain_bounds=spec.space.gain_bounds)
    tuned = table[table.gains == "tuned"].sort_values("scenario_seed")
    np.testing.assert_array_equal(tuned["scenario_seed"], seeds)
    np.testing.assert_array_equal(tuned["J"], direct.J[:, 0])
    np.testing.assert_array_equal(tuned["min_clearance_m"], direct.min_clearance[:, 0])
    assert list(tuned["status"]) == [s for s in np.array(direct.status_names).reshape(4, 1)[:, 0]]
    assert set(table.gains) == {"tuned", "hand_set", "paper_sapso"} and len(table) == 12
    np.testing.assert_array_equal(tuned["horizon_s"], direct.horizon[:, 0])
    # every held-out flight again at dt = 1 ms: its J and status per row, and the rates count the 1 ms status
    from pso_payload.sim.assess import fine_step_setup

    fine = simulate(scenarios, gains, setup=fine_step_setup(spec.setup()), gain_bounds=spec.space.gain_bounds)
    np.testing.assert_array_equal(tuned["J_fine_step"], fine.J[:, 0])
    assert list(tuned["status_fine_step"]) == list(np.array(fine.status_names).reshape(4, 1)[:, 0])
    saved = json.loads((robust_job / ev.EVALUATION_SUMMARY).read_text())
    assert saved["tuned"]["J_median"] == pytest.approx(float(np.median(direct.J[:, 0])))
    fine_names = list(tuned["status_fine_step"])
    assert saved["tuned"]["statuses"] == {k: fine_names.count(k) for k in set(fine_names)}
    assert saved["tuned"]["success_rate"] == fine_names.count("reached") / 4 == saved["tuned"]["delivery_rate"]
    assert saved["tuned"]["status_changed_at_fine_step"] == int(np.sum(tuned["status"] != tuned["status_fine_step"]))
    assert saved["horizon_s"] == list(direct.horizon[:, 0]) and saved["fine_step_s"] == 1e-3
    # and once more with only the plant at 1 ms (10 RK4 sub-steps, the controllers at the job's dt): not counted
    from pso_payload.sim.assess import fine_plant_setup

    plant = simulate(scenarios, gains, setup=fine_plant_setup(spec.setup()), gain_bounds=spec.space.gain_bounds)
    np.testing.assert_array_equal(tuned["J_fine_plant"], plant.J[:, 0])
    assert list(tuned["status_fine_plant"]) == list(np.array(plant.status_names).reshape(4, 1)[:, 0])
    assert not np.array_equal(plant.J[:, 0], fine.J[:, 0]) and not np.array_equal(plant.J[:, 0], direct.J[:, 0])
    assert saved["fine_plant_substeps"] == 10
    from pso_payload.pipeline.provenance import source_commit

    assert saved["evaluation_commit"] == source_commit() == summary.git_commit  # the same code made job and evaluation
    assert saved["tuned"]["status_changed_with_fine_plant"] == int(np.sum(tuned["status"] != tuned["status_fine_plant"]))
    # the job's own summary: the 1 ms status and the horizon of every training scenario (K = 2)
    train = spec.training_scenarios()
    tr_fine = simulate(train, gains, setup=fine_step_setup(spec.setup()), gain_bounds=spec.space.gain_bounds)
    assert summary.train_status_fine_step == list(np.array(tr_fine.status_names))
    assert summary.status_fine_step == summary.train_status_fine_step[0]
    assert summary.train_horizon_s == list(tr_fine.horizon[:, 0]) and summary.horizon_s == summary.train_horizon_s[0]
    import hashlib

    assert saved["evaluation_sha256"] == hashlib.sha256((robust_job / ev.EVALUATION).read_bytes()).hexdigest()
    ok, text = verify_recording(robust_job / ev.HELDOUT_RECORDING)
    assert ok, text


def test_cli(robust_job, tmp_path):
    p = subprocess.run([sys.executable, "-m", "pso_payload.evaluate", str(robust_job), "--scenarios", "3"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "3 held-out scenarios" in p.stdout and "collision probability" in p.stdout
    bad = subprocess.run([sys.executable, "-m", "pso_payload.evaluate", str(robust_job), "--scenarios", "0"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--scenarios must be in [1, 10000]" in bad.stderr
    empty = subprocess.run([sys.executable, "-m", "pso_payload.evaluate", str(tmp_path)], capture_output=True,
                           text=True, timeout=60)
    assert empty.returncode == 1 and "no complete job" in empty.stderr


def test_a_matching_evaluation_is_skipped_and_force_redoes_it(robust_job):
    first = ev.evaluate_job(robust_job, m=2)
    assert not first.get("skipped") and first["config_hash"] == read_summary(robust_job).config_hash
    again = ev.evaluate_job(robust_job, m=2)
    assert again["skipped"] and again["evaluation_sha256"] == first["evaluation_sha256"]
    assert not ev.evaluate_job(robust_job, m=3).get("skipped")  # another M: re-evaluated
    assert not ev.evaluate_job(robust_job, m=3, force=True).get("skipped")
    assert not ev.evaluate_job(robust_job, m=3, record=True).get("skipped")  # heldout.rrd asked for
    assert ev.evaluate_job(robust_job, m=3, record=True)["skipped"]
    s = read_summary(robust_job)
    assert ev.is_current(robust_job, dataclasses.replace(s, config_hash="other"), 3, "family", False) is None
    assert ev.is_current(robust_job, s, 3, "fixed", False) is None
    (robust_job / ev.EVALUATION).write_bytes((robust_job / ev.EVALUATION).read_bytes() + b"x")
    assert ev.is_current(robust_job, s, 3, "family", False) is None  # the table is not the one described
    p = subprocess.run([sys.executable, "-m", "pso_payload.evaluate", str(robust_job), "--scenarios", "3"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and "1 of 1 job(s) evaluated" in p.stdout
    p = subprocess.run([sys.executable, "-m", "pso_payload.evaluate", str(robust_job), "--scenarios", "3"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and "skipped" in p.stdout and "0 of 1 job(s) evaluated, 1 skipped" in p.stdout


def test_a_job_held_by_another_process_is_not_evaluated(robust_job, capsys, tmp_path):
    """The evaluation takes the job's lock: while another live process holds it, nothing is written."""
    import shutil

    robust_job = shutil.copytree(robust_job, tmp_path / robust_job.name)  # the module's job stays as it is
    before = {p.name: p.stat().st_mtime_ns for p in robust_job.iterdir()}
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from pso_payload.pipeline.locks import JobLock; "
                               f"JobLock({str(robust_job)!r}).acquire(); print('held', flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert ev.main([str(robust_job), "--scenarios", "2", "--force"]) == 1
        err = capsys.readouterr().err
        assert "not evaluated: locked by pid" in err and "rerun after it ends" in err
        after = {p.name: p.stat().st_mtime_ns for p in robust_job.iterdir() if p.name != ".lock"}
        assert after == {k: v for k, v in before.items() if k != ".lock"}  # nothing rewritten
    finally:
        holder.kill()
        holder.wait()
    assert ev.main([str(robust_job), "--scenarios", "2", "--force"]) == 0  # the lock died with its process
