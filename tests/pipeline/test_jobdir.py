"""The job-directory contract (pipeline/jobdir.py) and the faults of issue 24 it answers: a lock held for another
config is "busy, not run" (item 2), ``.hydra/config.yaml`` is sealed by the manifest (item 3), a summary that
contradicts its own convergence.parquet is damaged (item 4). Each fault test fails without its guarantee."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.pipeline import jobfiles as jf
from pso_payload.pipeline import runs as R
from pso_payload.pipeline.jobdir import (COMPLETE, DAMAGED, HYDRA_CONFIG, LOG, MANIFEST, OUTPUTS, SUMMARY,
                                         SUMMARY_VERSION, JobSummary, iter_jobs, read_job, read_manifest, read_summary)

QUICK = ["experiment=quick", "job.progress=false", "job.record=false"]


@pytest.fixture(scope="module")
def hydra_job(tmp_path_factory, run_cli):
    """One complete quick job run through the command line (so with ``.hydra/``), copied by the tests."""
    d = tmp_path_factory.mktemp("hydra") / "job"
    p = run_cli([*QUICK, f"hydra.run.dir={d}"], cwd=d.parent)
    assert p.returncode == 0, p.stderr[-3000:]
    return d


def copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def reseal(d: Path, **changes) -> None:
    """Edit summary.json and write a matching manifest, as someone covering their tracks would."""
    s = json.loads((d / SUMMARY).read_text())
    s.update(changes)
    (d / SUMMARY).write_text(json.dumps(s, indent=2))
    jf.write_manifest(d, read_manifest(d)["files"], s["config_hash"])


# --------------------------------------------------------------------------- the summary, versions


def test_summary_json_is_the_dataclass_and_version_1_reads_as_written(hydra_job, tmp_path):
    s = read_summary(hydra_job)
    raw = json.loads((hydra_job / SUMMARY).read_text())
    assert raw["version"] == SUMMARY_VERSION and list(raw) == list(s.to_dict()) and s.extra == {}
    assert JobSummary.from_dict(s.to_dict()) == s
    v1 = {k: v for k, v in raw.items() if k != "version"}  # what the code before version 2 wrote
    for old, new in (("J_ref", "J_fine_step"), ("J_rel_error", "J_fine_step_rel_error"),
                     ("reference_dt_s", "fine_step_s")):
        v1[old] = v1.pop(new)
    old = JobSummary.from_dict(v1)
    assert old.version == 1 and dataclasses.replace(old, version=SUMMARY_VERSION) == s
    assert old.J_fine_step == s.J_fine_step and old.fine_step_s == 1e-3
    del v1["collision_margin_m"]  # jobs from before the margin existed flew without one
    assert JobSummary.from_dict(v1).collision_margin_m == 0.0
    with pytest.raises(ValueError, match="version 99"):
        JobSummary.from_dict({**raw, "version": 99})
    with pytest.raises(ValueError, match="not a JSON object"):
        JobSummary.from_dict([1, 2])
    d = copy(hydra_job, tmp_path / "v1")
    (d / SUMMARY).write_text(json.dumps(v1))
    jf.write_manifest(d, read_manifest(d)["files"], s.config_hash)
    assert read_job(d).state == COMPLETE  # an old job is read, not refused


def test_iter_jobs_finds_every_job_once_with_its_state(hydra_job, tmp_path):
    root = tmp_path / "sweep"
    copy(hydra_job, root / "a")
    copy(hydra_job, root / "b")
    (root / "b" / OUTPUTS[0]).unlink()
    (root / "c" / ".hydra").mkdir(parents=True)  # killed before its summary
    copy(hydra_job, root / ".tmp-x-1" / "d")  # a directory being written: not a job
    found = {r.name: r for r in iter_jobs([root, root / "a"])}
    assert list(found) == ["a", "b", "c"]
    assert found["a"].state == COMPLETE and found["a"].reason is None and found["a"].summary.complete
    assert found["b"].state == DAMAGED and f"{OUTPUTS[0]}: missing" in found["b"].reason
    assert found["c"].state == "incomplete" and found["c"].summary is None
    with pytest.raises(FileNotFoundError, match="no such directory"):
        list(iter_jobs([tmp_path / "nope"]))


# --------------------------------------------------------------------------- issue 24, item 3: .hydra/config.yaml


def test_an_altered_hydra_config_is_detected_by_every_reader(hydra_job, tmp_path, run_cli):
    d = copy(hydra_job, tmp_path / "job")
    assert HYDRA_CONFIG in read_manifest(d)["files"]
    cfg = d / HYDRA_CONFIG
    text = cfg.read_text()
    assert "collision_margin: 0.5" in text
    cfg.write_text(text.replace("collision_margin: 0.5", "collision_margin: 0.1"))
    rec = read_job(d)
    assert rec.state == DAMAGED and f"{HYDRA_CONFIG}: SHA-256 differs" in rec.reason
    assert R.runs_table([d]).loc[0, "status"] == "damaged"
    p = run_cli([str(d), "--scenarios", "2"], cwd=tmp_path, module="pso_payload.evaluate")
    assert p.returncode == 1 and f"not evaluated: damaged: {HYDRA_CONFIG}" in p.stderr, p.stderr[-2000:]
    assert not (d / "evaluation.json").exists()
    # a version-1 manifest does not seal the config: the evaluation still refuses a config of another hash
    m = read_manifest(d)
    m["version"] = 1
    del m["files"][HYDRA_CONFIG]
    jf.write_json(d / MANIFEST, m)
    assert read_job(d).state == COMPLETE
    p = run_cli([str(d), "--scenarios", "2"], cwd=tmp_path, module="pso_payload.evaluate")
    assert p.returncode == 1 and "has config hash" in p.stderr and "(altered)" in p.stderr, p.stderr[-2000:]
    assert not (d / "evaluation.json").exists()


def test_resume_redoes_a_job_whose_hydra_config_was_altered(hydra_job, tmp_path, run_cli):
    d = copy(hydra_job, tmp_path / "job")
    original = (d / HYDRA_CONFIG).read_text()
    (d / HYDRA_CONFIG).write_text(original + "# edited\n")
    p = run_cli([*QUICK, f"hydra.run.dir={d}"], cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    assert f"redo {d}: {HYDRA_CONFIG}: " in p.stdout + p.stderr and "(kept)" not in p.stdout
    assert (d / HYDRA_CONFIG).read_text() == original and read_job(d).state == COMPLETE


# --------------------------------------------------------------------------- issue 24, item 4: summary vs convergence


def test_a_resealed_summary_that_contradicts_convergence_is_damaged(hydra_job, tmp_path, run_cli):
    d = copy(hydra_job, tmp_path / "job")
    s = read_summary(d)
    low = s.J / 2  # a J below anything the optimiser found
    reseal(d, J=low, objective=low, best_fitness=low)
    rec = read_job(d)
    assert rec.state == DAMAGED and rec.reason.startswith(f"{SUMMARY}: best_fitness = {low!r} contradicts "
                                                          "convergence.parquet (final gbest")
    assert R.runs_table([d]).loc[0, "status"] == "damaged"
    assert [r.state for r in iter_jobs([tmp_path])] == [DAMAGED]  # the report and the studies see the same
    reseal(d, J=s.J, objective=s.objective, best_fitness=s.best_fitness)  # only J changed
    reseal(d, J=low)
    assert "J = " in read_job(d).reason
    p = run_cli([*QUICK, f"hydra.run.dir={d}"], cwd=tmp_path)  # resume does not keep it
    assert p.returncode == 0 and "(kept)" not in p.stdout, p.stdout[-2000:]
    assert read_summary(d).J == s.J and read_job(d).state == COMPLETE


# --------------------------------------------------------------------------- issue 24, item 2: busy, not run


def test_a_job_held_for_another_config_is_busy_not_run_never_kept(hydra_job, tmp_path, lock_holder, run_cli):
    sweep = tmp_path / "sweep"
    name = "seed=0,sim.swing_limit=0.6"  # Hydra's override_dirname of the job below
    d = copy(hydra_job, sweep / name)  # the complete result of another config, held by a live process
    other = read_summary(d)
    before = {p.name: p.read_bytes() for p in d.iterdir() if p.is_file() and p.name not in (".lock", LOG)}
    mine = C.config_hash(C.compose([*QUICK, "sim.swing_limit=0.6", "seed=0"]))
    assert mine != other.config_hash
    with lock_holder(d, other.config_hash) as h:
        p = run_cli(["-m", "seed=0", *QUICK, "sim.swing_limit=0.6", f"hydra.sweep.dir={sweep}"], cwd=tmp_path)
        out = p.stdout[p.stdout.index("== pso_payload.run: sweep"):]
        assert p.returncode == 1, p.stdout[-3000:] + p.stderr[-3000:]
        assert "1 job(s): 1 busy" in out and "(kept)" not in out
        assert f"{name}: busy, not run: locked by pid {h.pid} on host" in out and f"config {other.config_hash}" in out
        assert f"(this job: config {mine})" in out and "busy = busy, not run" in out
        assert f"pso_payload.run: 1 of 1 job(s) not run (busy): {name} (busy)" in p.stderr
        after = {p.name: p.read_bytes() for p in d.iterdir() if p.is_file() and p.name not in (".lock", LOG)}
        assert after == before  # nothing of the holder's job touched (the job log says it was not run)
        # the same config held by another process is that process's job: running, not busy
        s = J.run_job(C.compose(QUICK), d)
        assert s.status == "locked" and not s.complete
    (rec,) = [json.loads(ln) for ln in (sweep / "busy_jobs.jsonl").read_text().splitlines()]
    assert rec["job"] == name and rec["config_hash"] == mine
