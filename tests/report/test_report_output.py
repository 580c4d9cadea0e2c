"""Writing a report (core/output.py, core/cli.py; issue 24 items 10 and 11): leftovers of killed builds are removed,
concurrent builds swap one after the other, SIGTERM and a full disk leave the previous report and one line."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from pso_payload.report.core import cli
from pso_payload.report.core.output import atomic_dir

from tests.pipeline.test_reliability import fill, tmpfs


def dead_pid() -> int:
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid  # gone (reused only after the pid space wraps)


def test_leftovers_of_a_killed_build_are_removed_and_a_live_builders_kept(tmp_path):
    out = tmp_path / "reports" / "paper"
    out.parent.mkdir(parents=True)
    gone, live = dead_pid(), os.getppid()
    for name in (f".tmp-paper-{gone}", f".old-paper-{gone}", f".tmp-paper-{live}", f".tmp-other-{gone}"):
        (out.parent / name).mkdir()
        (out.parent / name / "README.md").write_text("half")
    with atomic_dir(out) as tmp:
        (tmp / "README.md").write_text("new")
    names = sorted(p.name for p in out.parent.iterdir())
    assert names == [f".tmp-other-{gone}", f".tmp-paper-{live}", "paper"]  # only paper's dead leftovers went
    assert (out / "README.md").read_text() == "new"


def _build_many(out: str, tag: str, n: int) -> None:
    for i in range(n):
        with atomic_dir(out) as tmp:
            (tmp / "a.txt").write_text(f"{tag}{i}")
            (tmp / "b.txt").write_text(f"{tag}{i}")


def test_concurrent_builds_of_one_report_never_fail_and_never_mix(tmp_path):
    out = tmp_path / "reports" / "quick"
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_build_many, args=(str(out), tag, 150)) for tag in "xyz"]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0, 0, 0]  # no error at the rename
    assert (out / "a.txt").read_text() == (out / "b.txt").read_text()  # one build's files, not a mix
    assert sorted(p.name for p in out.parent.iterdir()) == ["quick"]


def test_a_full_disk_is_one_line_and_the_previous_report_stays(tmp_path, capsys):
    with tmpfs(tmp_path / "disk", "3m") as disk:
        out = disk / "report"
        with atomic_dir(out) as tmp:
            (tmp / "README.md").write_text("previous")
        fill(disk, leave=100_000)

        def build():
            with atomic_dir(out) as tmp:
                (tmp / "big.bin").write_bytes(b"\0" * 1_000_000)
            return "built"

        assert cli.run("python -m pso_payload.report", build) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "No space left on device" in err[0] and "previous report is unchanged" in err[0]
        assert (out / "README.md").read_text() == "previous"
        assert sorted(p.name for p in disk.iterdir()) == ["filler", "report"]  # no temporary directory left


SLOW_BUILD = """
import sys, time
from pso_payload.report.core import cli
from pso_payload.report.core.output import atomic_dir

def build():
    with atomic_dir(sys.argv[1]) as tmp:
        (tmp / "README.md").write_text("new")
        print("building", flush=True)
        time.sleep(60)
    return "built"

raise SystemExit(cli.run("prog", build))
"""


def test_sigterm_during_a_build_removes_its_temporary_directory(tmp_path):
    out = tmp_path / "reports" / "paper"
    with atomic_dir(out) as tmp:
        (tmp / "README.md").write_text("previous")
    p = subprocess.Popen([sys.executable, "-c", SLOW_BUILD, str(out)], stdout=subprocess.PIPE, text=True,
                         cwd=Path(__file__).resolve().parents[2])
    try:
        assert p.stdout.readline().strip() == "building"
        assert any(x.name.startswith(".tmp-paper-") for x in out.parent.iterdir())
        t0 = time.monotonic()
        p.send_signal(signal.SIGTERM)
        assert p.wait(30) == 143 and time.monotonic() - t0 < 10
    finally:
        p.kill()
    assert sorted(x.name for x in out.parent.iterdir()) == ["paper"]
    assert (out / "README.md").read_text() == "previous"
