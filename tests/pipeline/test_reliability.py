"""Fault injection on job directories (issue 14): damaged files, a summary that is not an object, a job
killed before its manifest, a directory another process holds, two sweeps in one directory, a full
disk and a read-only job directory. Every test would fail without the guarantee it names."""

from __future__ import annotations

import contextlib
import errno
import json
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.pipeline import jobfiles as jf
from pso_payload.pipeline import locks
from pso_payload.pipeline import runs as R
from pso_payload.pipeline.jobdir import (FAILURES, MANIFEST, OBSTACLES, OUTPUTS, PARTICLES, RECORDING, SUMMARY,
                                         TMP_PREFIX, TRAJECTORY, check_manifest, file_entry, iter_jobs, read_manifest,
                                         read_summary)

QUICK = ["experiment=quick", "job.progress=false"]


@pytest.fixture(scope="module")
def done_job(tmp_path_factory):
    """One complete quick job (in-process), copied by the tests that damage it."""
    d = tmp_path_factory.mktemp("job") / "job"
    s = J.run_job(C.compose([*QUICK, "job.record=false"]), d)
    assert s.complete, s.error
    return d


def copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def flip(path: Path, n: int = 3) -> None:
    data = bytearray(path.read_bytes())
    for k in range(1, n + 1):
        data[k * len(data) // (n + 1)] ^= 0xFF
    path.write_bytes(bytes(data))


# --------------------------------------------------------------------------- manifest, resume, runs table


def test_manifest_lists_every_output_with_size_and_hash(done_job):
    m = read_manifest(done_job)
    assert set(m["files"]) == {SUMMARY, *OUTPUTS} and m["config_hash"] == read_summary(done_job).config_hash
    for name, entry in m["files"].items():
        assert entry == file_entry(done_job / name)
    assert check_manifest(done_job, OUTPUTS) == []
    assert check_manifest(done_job, (RECORDING,)) == [f"{RECORDING}: not in the manifest"]


@pytest.mark.parametrize("damage", ["truncate", "flip", "summary_list", "no_manifest", "tampered_manifest"])
def test_resume_redoes_a_damaged_job_and_restores_it(done_job, tmp_path, damage, caplog):
    d = copy(done_job, tmp_path / "job")
    traj = d / TRAJECTORY
    original = {n: (d / n).read_bytes() for n in OUTPUTS}
    if damage == "truncate":
        with open(traj, "r+b") as f:
            f.truncate(1000)
    elif damage == "flip":
        flip(traj)  # same size, different content: only the hash sees it
    elif damage == "summary_list":
        (d / SUMMARY).write_text("[1, 2]")
    elif damage == "no_manifest":
        (d / MANIFEST).unlink()  # killed between summary.json and manifest.json
    else:
        m = read_manifest(d)
        m["files"]["../escape"] = {"size": 1, "sha256": "0"}
        jf.write_json(d / MANIFEST, m)
    cfg = C.compose([*QUICK, "job.record=false"])
    assert J.completed_summary(d, C.config_hash(cfg), record=False) is None
    with caplog.at_level("INFO"):
        s = J.run_job(cfg, d)
    assert s.complete is True and s.status != "failed"  # redone, not recorded as failed
    assert "skip " not in caplog.text
    assert check_manifest(d, OUTPUTS) == []
    for n, data in original.items():  # the same config gives the same bytes
        assert (d / n).read_bytes() == data, n


def test_runs_table_names_every_damaged_job(done_job, tmp_path):
    root = tmp_path / "sweep"
    ok = copy(done_job, root / "ok")
    trunc = copy(done_job, root / "truncated")
    with open(trunc / TRAJECTORY, "r+b") as f:
        f.truncate(1000)
    flip(trunc / PARTICLES)
    (trunc / OBSTACLES).unlink()
    (copy(done_job, root / "listed") / SUMMARY).write_text("[1, 2]")
    (copy(done_job, root / "killed") / MANIFEST).unlink()
    df = R.runs_table([root]).set_index("job")
    assert df.loc["ok", "complete"] == True and df.loc["ok", "status"] == read_summary(ok).status  # noqa: E712
    bad = df.loc["truncated"]
    assert bad.status == "damaged" and bad.complete == False  # noqa: E712
    for text in ("trajectory.parquet: 1000 bytes", "particles.parquet: SHA-256 differs", "obstacles.parquet: missing"):
        assert text in bad.error, bad.error
    assert df.loc["listed", "status"] == "damaged" and "not a JSON object" in df.loc["listed", "error"]
    assert df.loc["killed", "status"] == "incomplete" and "manifest.json: missing" in df.loc["killed", "error"]
    assert R.main([str(root), "--out", str(tmp_path / "runs.parquet")]) == 0  # the CLI does not crash either


# --------------------------------------------------------------------------- locks


def test_a_job_held_by_a_live_process_is_skipped_and_its_temp_files_kept(tmp_path, caplog, lock_holder):
    d = tmp_path / "job"
    d.mkdir()
    cfg = C.compose([*QUICK, "job.record=false"])
    with lock_holder(d) as p:
        tmp = d / f"{TMP_PREFIX}{TRAJECTORY}-{p.pid}"  # the holder's in-flight file
        tmp.write_bytes(b"PAR1 in flight")
        assert locks.holder(d) == f"pid {p.pid} on host {__import__('socket').gethostname()}"  # no config named
        with caplog.at_level("INFO"):
            s = J.run_job(cfg, d)
        assert s.status == "locked" and not s.complete and f"pid {p.pid}" in s.error
        assert f"skip {d}: locked by pid {p.pid}" in caplog.text
        assert tmp.exists() and not (d / SUMMARY).exists()  # nothing touched
        runs = R.runs_table([tmp_path]).set_index("job")
        assert runs.loc["job", "status"] == "running" and f"pid {p.pid}" in runs.loc["job", "error"]
    assert locks.holder(d) is None  # the lock died with its process
    s = J.run_job(cfg, d)
    assert s.complete and not tmp.exists()  # now the writer is gone: its temp file is removed


def test_two_sweeps_in_one_directory_compute_every_job_once(tmp_path):
    d = tmp_path / "sweep"
    base = [*QUICK, "job.record=false", "budget.particles=20", "budget.iterations=12", f"hydra.sweep.dir={d}"]
    cmd = [sys.executable, "-m", "pso_payload.run", "-m"]
    # started together, in opposite orders: after their first job both arrive at seed 1 at about the same time
    procs = [subprocess.Popen([*cmd, seeds, *base], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True) for seeds in ("seed=0,1,2", "seed=2,1,0")]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs), outs[0][-2000:] + outs[1][-2000:]
    both = "".join(outs)
    assert "job failed" not in both and "Traceback" not in both
    assert both.count("] - done: ") == 3  # every job computed exactly once
    assert all("] - done: " in out for out in outs), "the sweeps did not overlap; make the jobs longer"
    for seed in range(3):
        assert check_manifest(d / f"budget.iterations=12,budget.particles=20,seed={seed}", OUTPUTS) == []
    assert not list(d.rglob(f"{TMP_PREFIX}*"))


# --------------------------------------------------------------------------- full disk, unwritable directory


@contextlib.contextmanager
def tmpfs(path: Path, size: str = "3m", ro: bool = False):
    path.mkdir(parents=True, exist_ok=True)
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}" + (",ro" if ro else ""), "tmpfs", str(path)],
                       capture_output=True, text=True)
    if p.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root): {p.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def fill(path: Path, leave: int = 0) -> None:
    """Fill the file system of ``path`` up, then give back ``leave`` bytes."""
    filler = path / "filler"
    with open(filler, "wb", buffering=0) as f:  # unbuffered: closing it has nothing left to flush onto the full disk
        try:
            while True:
                f.write(b"\0" * 65536)
        except OSError as exc:
            assert exc.errno == errno.ENOSPC
    if leave:
        with open(filler, "r+b") as f:
            f.truncate(max(0, filler.stat().st_size - leave))


def _fails_at_once_with_enospc(write, what: str) -> None:
    """``write()`` on a full disk raises ENOSPC within 15 s (run in a thread: a hang fails the test)."""
    outcome = {}

    def run():
        try:
            write()
        except BaseException as exc:  # noqa: BLE001
            outcome["error"] = exc

    t0 = time.monotonic()
    th = threading.Thread(target=run, daemon=True)
    th.start()
    th.join(timeout=60)
    assert not th.is_alive(), f"{what} hangs on a full disk"
    assert time.monotonic() - t0 < 15
    err = outcome.get("error")
    assert isinstance(err, OSError) and err.errno == errno.ENOSPC, err


def test_heldout_recording_on_a_full_disk_fails_at_once(tmp_path):
    """heldout.rrd (the evaluation stage's recording) is built in memory too: ENOSPC at once, no hang."""
    from pso_payload.pipeline.heldout_recording import write_heldout_recording
    from pso_payload.sim.closed_loop import simulate

    spec = C.build(C.compose(QUICK))
    sc = spec.scenario()
    traj = simulate(sc, np.full((1, 6), 0.5), setup=spec.setup(), record=[0]).trajectories[0]
    with tmpfs(tmp_path / "disk") as disk:
        fill(disk)
        _fails_at_once_with_enospc(lambda: write_heldout_recording(disk / "heldout.rrd", [sc] * 3, [traj] * 3,
                                                                   ["reached"] * 3, title="t"), "heldout.rrd")
        assert sorted(p.name for p in disk.iterdir()) == ["filler"]  # no temp file left


def test_recording_on_a_full_disk_fails_at_once(tmp_path):
    from pso_payload.optim.registry import optimise
    from pso_payload.pipeline import recording
    from pso_payload.sim.closed_loop import simulate
    from pso_payload.sim.fitness import make_fitness
    from pso_payload.sim.gains import GAIN_BOUNDS

    spec = C.build(C.compose(QUICK))
    sc = spec.scenario()
    fit = make_fitness(sc, setup=spec.setup())
    res = optimise(spec.optimiser, fit, np.array([GAIN_BOUNDS] * 6), spec.budget, np.random.default_rng(0),
                   lambda k, r: None)
    traj = simulate(sc, np.asarray(res.best_position)[None], setup=spec.setup(), record=[0]).trajectories[0]
    with tmpfs(tmp_path / "disk") as disk:
        fill(disk)
        _fails_at_once_with_enospc(lambda: recording.write_recording(disk / RECORDING, sc, traj, res),
                                   "the recording")
        assert sorted(p.name for p in disk.iterdir()) == ["filler"]  # no temp file left


def test_sweep_goes_on_past_a_full_and_a_read_only_job_directory(tmp_path, run_cli):
    d = tmp_path / "sweep"
    with tmpfs(d / "seed=0", "3m") as full, tmpfs(d / "seed=1", "64k", ro=True):
        fill(full, leave=200_000)  # room for the small files, not for the trajectory and the recording
        t0 = time.monotonic()
        p = run_cli(["-m", "seed=0,1,2", *QUICK, f"hydra.sweep.dir={d}"], cwd=tmp_path, timeout=240)
        elapsed = time.monotonic() - t0
        out = p.stdout + p.stderr
        assert p.returncode == 1, out[-3000:]  # the sweep went on, then names the two failed jobs
        assert "2 of 3 job(s) failed" in p.stderr and "seed=0" in p.stderr and "seed=1" in p.stderr
        assert "Unable to configure handler" not in out and "cannot write the job log" in out
        s0 = read_summary(full)  # written after the failed file was cleaned away
        assert s0.status == "failed" and "No space left on device" in s0.error and s0.wall_time_s < 30
        assert not (full / MANIFEST).exists() and not list(full.glob(f"{TMP_PREFIX}*"))
        table = R.runs_table([d]).set_index("job")
        assert table.loc["seed=0", "status"] == "failed"
    assert check_manifest(d / "seed=2", (*OUTPUTS, RECORDING)) == []  # the sweep went on
    (rec,) = [json.loads(ln) for ln in (d / FAILURES).read_text().splitlines()]
    assert rec["job"] == "seed=1" and rec["seed"] == 1 and "Read-only file system" in rec["error"]
    table = R.runs_table([d]).set_index("job")
    assert table.loc["seed=1", "status"] == "failed" and "Read-only" in table.loc["seed=1", "error"]
    assert table.loc["seed=2", "complete"] == True  # noqa: E712
    found = {rec.name: rec for rec in iter_jobs([d])}  # what every reader (the report too) sees
    assert found["seed=1"].state == "failed" and "Read-only file system" in found["seed=1"].reason
    assert found["seed=1"].summary.seed == 1
    from pso_payload.report.paper.collect import discover

    nu = {(r["kind"], r["seed"]): r["reason"] for r in discover([d]).not_used}
    assert "Read-only file system" in nu[("failed", 1)]  # the report lists it too
    assert elapsed < 200


def test_runs_table_on_a_full_disk_is_one_line_and_keeps_the_previous_table(tmp_path, fake_job, capsys):
    """python -m pso_payload.runs with no room for runs.parquet (issue 24.10): exit 1, one line, no traceback."""
    d = tmp_path / "sweep"
    fake_job(d / "seed=0", {"variant": "classic", "seed": 0, "layout": "paper", "J": 10.0, "status": "reached",
                            "complete": True, "version": 2})
    with tmpfs(tmp_path / "disk") as disk:
        out = disk / "runs.parquet"
        assert R.main([str(d), "--out", str(out)]) == 0
        previous = out.read_bytes()
        fill(disk)
        capsys.readouterr()
        assert R.main([str(d), "--out", str(out)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "No space left on device" in err[0] and "Traceback" not in err[0]
        assert out.read_bytes() == previous and sorted(p.name for p in disk.iterdir()) == ["filler", "runs.parquet"]
