"""End to end through ``python -m pso_payload.run`` at the quick budget: outputs read back, runs table,
resume (also after a kill), a failing job in a sweep, identical Parquet with the basic and joblib
launchers, threads per worker, Ray and submitit_local launchers, the progress bar."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.pipeline import recording as rec
from pso_payload.pipeline import jobfiles as jf
from pso_payload.pipeline.jobdir import (CONVERGENCE, MANIFEST, OBSTACLES, PARTICLES, RECORDING, SUMMARY, TMP_PREFIX,
                                         TRAJECTORY, JobSummary, read_summary)
from pso_payload.sim.gains import GAIN_NAMES

QUICK = ["experiment=quick", "job.progress=false"]
FILES = (SUMMARY, TRAJECTORY, CONVERGENCE, PARTICLES, OBSTACLES, RECORDING, MANIFEST)


def run(args, cwd, env=None, timeout=300, module="pso_payload.run"):
    p = subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                       timeout=timeout, env=env)
    return p


def summaries(root: Path) -> dict[str, JobSummary]:
    return {p.parent.name: read_summary(p.parent) for p in sorted(root.rglob(SUMMARY))}


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """One quick sweep over the four variants with the basic launcher."""
    root = tmp_path_factory.mktemp("sweep")
    d = root / "basic"
    p = run(["-m", "variant=classic,tviw,sapso,de", *QUICK, f"hydra.sweep.dir={d}"], cwd=root)
    assert p.returncode == 0, p.stderr[-3000:]
    return d, p


def test_sweep_writes_every_output(sweep):
    d, _ = sweep
    s = summaries(d)
    assert set(s) == {f"variant={v}" for v in ("classic", "tviw", "sapso", "de")}
    for name, summary in s.items():
        for f in FILES:
            assert (d / name / f).is_file(), (name, f)
        assert not list((d / name).glob(f"{TMP_PREFIX}*"))
        assert list(json.loads((d / name / SUMMARY).read_text())) == list(JobSummary().to_dict())  # every field
        assert summary.complete is True and summary.error is None
        assert summary.variant == name.split("=")[1] and summary.seed == 0 and summary.layout == "paper"
        assert summary.status in ("reached", "timeout", "collision", "diverged", "stuck", "swing")
        assert set(summary.gains) == set(GAIN_NAMES)
        assert summary.search_space == "log" and (summary.gain_lower, summary.gain_upper) == ([1e-4] * 6, [10.0] * 6)
        assert all(lo <= summary.gains[g] <= hi for g, lo, hi in zip(GAIN_NAMES, summary.gain_lower, summary.gain_upper))
        assert summary.evaluations == summary.particles * summary.iterations == 18
        assert summary.package_version and len(summary.config_hash) == 16
        assert summary.start == [0.0, 0.0, 0.0] and summary.target == [45.0, 60.0, -10.0]
        assert (summary.tviw_schedule is not None) == (summary.variant == "tviw")
        assert summary.wall_time_s > summary.fitness_time_s > 0
        assert summary.J == pytest.approx(summary.best_fitness, rel=1e-12)  # the re-flight is the best


def test_parquet_read_back(sweep):
    d, _ = sweep
    job = d / "variant=classic"
    s = read_summary(job)
    conv = pd.read_parquet(job / CONVERGENCE)
    assert len(conv) == s.iterations and list(conv["iteration"]) == list(range(s.iterations))
    assert conv["gbest"].iloc[-1] == pytest.approx(s.J, rel=1e-12)
    assert set(conv["variant"]) == {"classic"} and set(conv["layout"]) == {"paper"}
    parts = pd.read_parquet(job / PARTICLES)
    assert len(parts) == s.evaluations
    assert parts["fitness"].min() == pytest.approx(s.J, rel=1e-12)
    best = parts.loc[parts["fitness"].idxmin(), list(GAIN_NAMES)].to_numpy(float)
    np.testing.assert_allclose(best, [s.gains[k] for k in GAIN_NAMES], rtol=0, atol=0)
    obs = pd.read_parquet(job / OBSTACLES)
    assert obs["moving"].any() and (~obs["moving"]).any() and set(obs["kind"]) <= {"box", "cylinder"}
    assert (obs["horizon_s"] == s.horizon_s).all() and 60.0 < s.horizon_s < 65.0  # paper's scenario horizon
    traj = pd.read_parquet(job / TRAJECTORY)
    units = jf.read_units(job / TRAJECTORY)
    for col in ("t_s", "payload_x_m", "quad_vx_m_s", "thrust_N", "torque_x_Nm", "swing_rad", "clearance_m"):
        assert col in traj.columns and units[col] == jf.unit_of(col)


def test_summary_agrees_with_the_trajectory_file(sweep):
    """A quick job (18 flights) need not settle; its summary must describe the recorded flight."""
    d, _ = sweep
    job = d / "variant=classic"
    s = read_summary(job)
    traj = pd.read_parquet(job / TRAJECTORY)
    target = np.array(s.target)
    final = traj[["payload_x_m", "payload_y_m", "payload_z_m"]].to_numpy()[-1]
    assert traj["payload_err_norm_m"].iloc[0] > 70  # it started 76 m away
    assert np.linalg.norm(final - target) < 0.5 * traj["payload_err_norm_m"].iloc[0]  # and flew towards the target
    assert s.min_clearance_m == pytest.approx(traj["clearance_m"].min(), abs=0.2)
    if s.status == "reached":
        assert s.settling_time_s is not None and np.linalg.norm(final - target) < 0.25
    else:
        assert s.settling_time_s is None


def test_recording_of_a_job(sweep):
    d, _ = sweep
    job = d / "variant=sapso"
    ok, out = rec.verify_recording(job / RECORDING)
    assert ok, out
    info = rec.read_recording(job / RECORDING)
    rows = len(pd.read_parquet(job / TRAJECTORY))
    ents = info["entities"]
    for e in ("/world/quadrotor", "/world/cable", "/world/payload", "/world/leader", "/flight/errors/payload"):
        assert ents[e]["rows"] == rows
    assert ents["/optimiser/fitness/gbest"]["rows"] == read_summary(job).iterations
    assert info["blueprints"] == 2  # the flight's and the optimiser's (pipeline/recording.py)


def test_runs_table(sweep, tmp_path):
    d, _ = sweep
    out = tmp_path / "runs.parquet"
    p = run([str(d), "--out", str(out)], cwd=tmp_path, module="pso_payload.runs")
    assert p.returncode == 0, p.stderr
    assert "4 job(s): 4 complete" in p.stdout and "sapso" in p.stdout
    df = pd.read_parquet(out)
    assert len(df) == 4 and set(df["variant"]) == {"classic", "tviw", "sapso", "de"}
    assert {"job", "J", "status", "k_mx", "k_tz", "config_hash", "error", "job_dir"} <= set(df.columns)


def test_rerun_skips_complete_jobs(sweep):
    d, first = sweep
    before = {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in d.rglob("*.parquet")}
    before.update({p: (p.stat().st_mtime_ns, p.read_bytes()) for p in d.rglob(SUMMARY)})
    p = run(["-m", "variant=classic,tviw,sapso,de", *QUICK, f"hydra.sweep.dir={d}"], cwd=d.parent)
    assert p.returncode == 0, p.stderr[-2000:]
    assert (p.stdout + p.stderr).count("skip ") == 4
    for path, (mtime, data) in before.items():
        assert path.stat().st_mtime_ns == mtime and path.read_bytes() == data, path


def test_same_config_same_parquet_basic_and_joblib(sweep, tmp_path):
    import joblib

    d, _ = sweep
    j = tmp_path / "joblib"
    p = run(["-m", "variant=classic,sapso", *QUICK, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
             f"hydra.sweep.dir={j}"], cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    for name in ("variant=classic", "variant=sapso"):
        a, b = read_summary(d / name), read_summary(j / name)
        assert a.config_hash == b.config_hash and a.J == b.J and a.gains == b.gains
        for f in (TRAJECTORY, CONVERGENCE, PARTICLES, OBSTACLES):
            pd.testing.assert_frame_equal(pd.read_parquet(d / name / f), pd.read_parquet(j / name / f),
                                          check_exact=True)
            assert (d / name / f).read_bytes() == (j / name / f).read_bytes(), f
        # 2 workers: loky gives each cores // 2 numba threads (no oversubscription)
        expected = max(1, joblib.cpu_count() // 2)
        assert f"{expected} numba thread(s) (NUMBA_NUM_THREADS)" in (j / name / "pso_payload.log").read_text()


def test_failing_job_is_recorded_and_the_sweep_goes_on(tmp_path):
    d = tmp_path / "sweep"
    p = run(["-m", "layout.n_static=14,200", "layout.max_tries=50", *QUICK, "job.record=false",
             f"hydra.sweep.dir={d}"], cwd=tmp_path)
    assert p.returncode == 1, p.stderr[-3000:]  # the sweep went on, then says a job failed (tests/pipeline/test_cli.py)
    s = summaries(d)
    bad = s["layout.max_tries=50,layout.n_static=200"]
    good = s["layout.max_tries=50,layout.n_static=14"]
    assert bad.complete is False and bad.status == "failed" and "could not place obstacle" in bad.error
    assert bad.version == 2 and bad.variant == "classic" and bad.config_hash
    assert good.complete is True
    p = run([str(d)], cwd=tmp_path, module="pso_payload.runs")
    assert "could not place obstacle" in p.stdout and "1 complete, 1 failed" in p.stdout


def test_single_run_from_any_cwd_and_an_invalid_value_writes_nothing(tmp_path):
    p = run([*QUICK, "job.record=false", "variant=de"], cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    (summary,) = list((tmp_path / "outputs").rglob(SUMMARY))
    assert read_summary(summary.parent).variant == "de" and read_summary(summary.parent).complete is True
    p = run([*QUICK, "sim.dt=0.5", "hydra.run.dir=bad"], cwd=tmp_path)
    assert p.returncode == 2 and "sim.dt" in p.stderr
    assert not (tmp_path / "bad").exists()  # refused before Hydra made any directory

    s = J.run_job(C.compose([*QUICK, "sim.dt=0.5"]), tmp_path / "direct")  # run_job itself still refuses it
    assert s.status == "failed" and "sim.dt" in s.error and s.complete is False
    assert not (tmp_path / "direct" / TRAJECTORY).exists()  # failed before any simulation


def test_killed_sweep_resumes_without_redoing_or_losing_anything(tmp_path):
    d = tmp_path / "sweep"
    # 300 flights a job: long enough to be killed inside the second one (asserted below), short enough to redo
    args = ["-m", "seed=0,1,2", *QUICK, "budget.particles=30", "budget.iterations=10", f"hydra.sweep.dir={d}"]
    proc = subprocess.Popen([sys.executable, "-m", "pso_payload.run", *args], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    names = [f"budget.iterations=10,budget.particles=30,seed={i}" for i in range(3)]  # Hydra's override_dirname
    first = d / names[0] / MANIFEST  # the completion marker
    deadline = time.monotonic() + 120
    while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # into the second job
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {name: s for name, s in summaries(d).items() if (d / name / MANIFEST).exists()}
    assert names[0] in done, "the first job did not finish before the kill"
    assert len(done) < 3, "the sweep finished before it could be interrupted; make the jobs longer"
    for job in d.iterdir():  # whatever exists under a final name is complete, never truncated
        for f in job.glob("*.parquet"):
            pd.read_parquet(f)
        if (job / RECORDING).exists():
            assert rec.verify_recording(job / RECORDING)[0]
    table = run([str(d)], cwd=tmp_path, module="pso_payload.runs")
    assert "incomplete" in table.stdout  # the interrupted job is listed, not silently missing
    kept = {name: (d / name / SUMMARY).read_bytes() for name in done}
    mtimes = {name: (d / name / SUMMARY).stat().st_mtime_ns for name in done}
    redo = next(n for n in names if n not in done)  # a writer of .hydra/ killed mid-write, whenever the kill landed
    (d / redo / ".hydra").mkdir(parents=True, exist_ok=True)
    (d / redo / ".hydra" / f"{TMP_PREFIX}config.yaml-1").write_text("half a config")

    p = run(args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    after = summaries(d)
    assert set(after) == set(names) and all(s.complete for s in after.values())
    for name in done:  # nothing finished is redone
        assert (d / name / SUMMARY).read_bytes() == kept[name]
        assert (d / name / SUMMARY).stat().st_mtime_ns == mtimes[name]
    assert (p.stdout + p.stderr).count("skip ") == len(done)
    assert not list(d.rglob(f"{TMP_PREFIX}*"))
    for name in after:
        for f in FILES:
            assert (d / name / f).is_file()


# --------------------------------------------------------------------------- in-process job


def test_resume_needs_the_same_config_hash(tmp_path):
    cfg = C.compose([*QUICK, "job.record=false"])
    a = J.run_job(cfg, tmp_path)
    assert a.complete
    mtime = (tmp_path / SUMMARY).stat().st_mtime_ns
    assert J.run_job(cfg, tmp_path) == read_summary(tmp_path)  # skipped: the stored summary
    assert (tmp_path / SUMMARY).stat().st_mtime_ns == mtime
    (tmp_path / PARTICLES).unlink()  # an output went missing: redo
    b = J.run_job(cfg, tmp_path)
    assert (tmp_path / PARTICLES).exists() and b.J == a.J
    c = J.run_job(C.compose([*QUICK, "job.record=false", "seed=5"]), tmp_path)  # other config: redo
    assert c.config_hash != a.config_hash and read_summary(tmp_path).seed == 5
    mtime = (tmp_path / SUMMARY).stat().st_mtime_ns
    J.run_job(C.compose([*QUICK, "job.record=false", "seed=5", "job.resume=false"]), tmp_path)
    assert (tmp_path / SUMMARY).stat().st_mtime_ns != mtime  # job.resume=false forces a rerun


def test_progress_bar_over_iterations(tmp_path, monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    err = Tty()
    monkeypatch.setattr(sys, "stderr", err)
    import tqdm

    class EveryUpdate(tqdm.tqdm):  # draw every update: a warm quick job takes less than mininterval
        def __init__(self, *args, **kwargs):
            kwargs["mininterval"] = 0
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(tqdm, "tqdm", EveryUpdate)
    cfg = C.compose(["experiment=quick", "job.record=false", "job.progress=true"])
    assert J.run_job(cfg, tmp_path).complete
    text = err.getvalue()
    assert "classic seed=0 paper" in text and "/3 [" in text and "it/s" in text and "gbest=" in text


def test_threads_per_job(monkeypatch):
    import numba

    old = numba.get_num_threads()
    try:
        for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "SLURM_CPUS_PER_TASK"):
            monkeypatch.delenv(var, raising=False)
        assert J.configure_threads(1) == (1, "job.threads") and numba.get_num_threads() == 1
        monkeypatch.setenv("OMP_NUM_THREADS", "1")
        assert J.configure_threads(None) == (1, "OMP_NUM_THREADS")
        monkeypatch.delenv("OMP_NUM_THREADS")
        monkeypatch.setenv("SLURM_CPUS_PER_TASK", "1")
        assert J.configure_threads(None) == (1, "SLURM_CPUS_PER_TASK")
        monkeypatch.delenv("SLURM_CPUS_PER_TASK")
        assert J.configure_threads(None) == (numba.config.NUMBA_NUM_THREADS, "all cores")
    finally:
        numba.set_num_threads(old)


# --------------------------------------------------------------------------- other launchers


def test_ray_launcher_local_cluster(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="extra [ray] (hydra-ray-launcher) not installed")
    d = tmp_path / "ray"
    env = {**os.environ, "RAY_AUTH_MODE": "disabled", "RAY_DEDUP_LOGS": "0"}
    p = run(["-m", "variant=classic,tviw", *QUICK, "hydra/launcher=ray_local", "hydra.launcher.ray.init.num_cpus=2",
             f"hydra.sweep.dir={d}"], cwd=tmp_path, env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    s = summaries(d)
    assert set(s) == {"variant=classic", "variant=tviw"} and all(v.complete for v in s.values())
    assert "numba thread(s) (OMP_NUM_THREADS)" in (d / "variant=classic" / "pso_payload.log").read_text()


def test_submitit_local_launcher(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher",
                        reason="extra [slurm] (hydra-submitit-launcher) not installed")
    d = tmp_path / "submitit"
    p = run(["-m", "variant=classic,sapso", *QUICK, "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5",
             f"hydra.sweep.dir={d}"], cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    s = summaries(d)
    assert set(s) == {"variant=classic", "variant=sapso"} and all(v.complete for v in s.values())
    assert json.dumps(s["variant=classic"].gains)
