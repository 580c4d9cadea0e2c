"""``python -m pso_payload.evaluate`` writes its files as one unit (issue 24.10 and 24.11): a full disk after the
table is written but before ``heldout.rrd`` leaves the previous evaluation byte for byte, is one line on stderr
naming the file and leaves no temporary file; what a killed evaluation left is removed by the next one; a reader
never pairs a table with the JSON of another evaluation."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from pso_payload.pipeline import evaluate as ev
from pso_payload.pipeline.jobdir import TMP_PREFIX, read_summary
from tests.pipeline.test_reliability import fill, tmpfs

FILES = (ev.EVALUATION, ev.EVALUATION_SUMMARY, ev.HELDOUT_RECORDING)


@pytest.fixture(scope="module")
def cli_job(tmp_path_factory):
    """One complete quick job written by the CLI (so its manifest seals .hydra/config.yaml, which evaluate reads)."""
    from tests.pipeline.conftest import run_module

    d = tmp_path_factory.mktemp("cli") / "job"
    p = run_module(["experiment=quick", "job.progress=false", "job.record=false", f"hydra.run.dir={d}"], cwd=d.parent)
    assert p.returncode == 0, p.stderr[-2000:]
    return d


def leftovers(job: Path) -> list[str]:
    return sorted(str(p.relative_to(job)) for p in job.rglob(f"{TMP_PREFIX}*"))


def test_a_full_disk_during_evaluate_keeps_the_previous_evaluation(cli_job, tmp_path, capsys):
    with tmpfs(tmp_path / "disk", "32m") as disk:
        job = shutil.copytree(cli_job, disk / "job")
        assert ev.main([str(job), "--scenarios", "2", "--record"]) == 0
        previous = {n: (job / n).read_bytes() for n in FILES}
        table, rrd = len(previous[ev.EVALUATION]), len(previous[ev.HELDOUT_RECORDING])
        room = 2 * table + 32768  # the table of 3 scenarios fits, the recording of 3 does not
        assert rrd > 2 * room, (table, rrd)  # else the disk would not fill up between the two
        fill(disk, leave=room)
        capsys.readouterr()
        assert ev.main([str(job), "--scenarios", "3", "--record", "--force"]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        assert f"could not write {job / ev.HELDOUT_RECORDING}: No space left on device" in err[0], err[0]
        assert "previous evaluation" in err[0] and "Traceback" not in err[0]
        for n, data in previous.items():  # the previous evaluation, byte for byte
            assert (job / n).read_bytes() == data, n
        assert leftovers(job) == []  # nor a staging directory or temporary file
        s = read_summary(job)
        assert ev.is_current(job, s, 2, "family", True)["held_out"] == 2  # and it is still a valid evaluation
        (disk / "filler").unlink()  # room again: the new evaluation goes in whole
        assert ev.main([str(job), "--scenarios", "3", "--record"]) == 0
        new = json.loads((job / ev.EVALUATION_SUMMARY).read_text())
        assert new["held_out"] == 3 and ev.is_current(job, s, 3, "family", True) is not None
        assert new["heldout_sha256"] == ev._sha256(job / ev.HELDOUT_RECORDING)
        assert all((job / n).read_bytes() != previous[n] for n in FILES) and leftovers(job) == []


def test_leftovers_of_a_killed_evaluation_are_removed_and_ignored_by_git(cli_job, tmp_path, capsys):
    job = shutil.copytree(cli_job, tmp_path / "job")
    stage = job / f"{ev.STAGE}4242"
    stage.mkdir()
    (stage / ev.EVALUATION_SUMMARY).write_text("{}")  # a killed evaluation: its staging directory
    (job / f"{TMP_PREFIX}{ev.EVALUATION}-4242").write_bytes(b"PAR1")  # and an older writer's temporary file
    (job / f"{TMP_PREFIX}{ev.HELDOUT_RECORDING}-4243").write_bytes(b"RRD")
    assert ev.main([str(job), "--scenarios", "2"]) == 0
    assert leftovers(job) == [] and (job / ev.EVALUATION).is_file()
    assert not (job / ev.HELDOUT_RECORDING).exists()
    stage.mkdir()
    assert ev.main([str(job), "--scenarios", "2"]) == 0 and "skipped" in capsys.readouterr().out
    assert leftovers(job) == []  # removed also when the evaluation itself is skipped
    repo = Path(__file__).resolve().parents[2]
    for name in (f"reports/x/job/{ev.STAGE}4242/{ev.EVALUATION}", f"reports/x/job/{TMP_PREFIX}{ev.EVALUATION}-1"):
        assert subprocess.run(["git", "-C", str(repo), "check-ignore", "-q", name]).returncode == 0, name


def test_a_reader_never_pairs_a_table_with_another_evaluations_json(cli_job, tmp_path, monkeypatch):
    """report/generalise: the table replaced by a newer evaluation while it is read is not used with the old JSON."""
    from pso_payload.report.generalise import collect

    job = shutil.copytree(cli_job, tmp_path / "job")
    assert ev.main([str(job), "--scenarios", "3"]) == 0
    newer = (job / ev.EVALUATION).read_bytes()
    assert ev.main([str(job), "--scenarios", "2"]) == 0
    summary = json.loads((job / "summary.json").read_text())
    got, flights, why = collect._evaluation(job, summary)
    assert got["held_out"] == 2 and len(flights) == 6 and why == ""  # the evaluation as it is
    read = collect.read_parquet

    def replaced_meanwhile(path, *a, **k):  # after the reader checked the table's SHA-256, before it reads it
        (job / ev.EVALUATION).write_bytes(newer)  # the newer evaluation's table lands, its JSON not yet
        return read(path, *a, **k)

    monkeypatch.setattr(collect, "read_parquet", replaced_meanwhile)
    got, flights, why = collect._evaluation(job, summary)
    assert got is None and flights is None and "replaced while it was read" in why
