"""``kill -9`` of the joblib driver at any moment of a sweep's start (issue 24.7): every process the sweep
started (loky workers, loky's resource tracker, the reaper itself) is gone within a few seconds.

Before the fix a kill within about a second of the workers starting left loky workers (idle: loky's
300 s idle timeout) and the resource tracker orphaned for 330 s to 11 min: the workers' driver watch
started only when a job started, and the reaper knew only the descendants it had seen in its last
once-a-second scan."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.pipeline.test_processes import QUICK, alive, processes

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table (Linux)")
REAPER = b"pso_payload.pipeline.lifetime"


def start_time(pid: int) -> int | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(text[text.rindex(")") + 2:].split()[19])


def cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").strip()
    except OSError:
        return b""


def marked(driver: int) -> set[int]:
    """Live processes whose environment carries the sweep's driver mark (what the driver started, at any depth)."""
    mark = f"PSO_PAYLOAD_DRIVER={socket.gethostname()}:{driver}".encode()
    out = set()
    for pid, (state, _, _) in processes().items():
        if state in ("Z", "X"):
            continue
        with contextlib.suppress(OSError):
            if mark in Path(f"/proc/{pid}/environ").read_bytes().split(b"\0"):
                out.add(pid)
    return out


def tree(pid: int) -> dict[int, int]:
    """pid -> start time of every live descendant of ``pid``."""
    procs = processes()
    found: set[int] = set()
    frontier = {pid}
    while frontier:
        frontier = {q for q, (st, ppid, _) in procs.items() if ppid in frontier and st not in ("Z", "X")} - found
        found |= frontier
    return {q: t for q in found if (t := start_time(q)) is not None}


@pytest.mark.parametrize("delay", [0.0, 0.2, 0.6, 1.0, 2.0])
def test_a_driver_killed_while_the_workers_start_leaves_no_process(tmp_path, delay):
    """SIGKILL the driver ``delay`` s after its first worker process appears; nothing it started survives 10 s."""
    d = tmp_path / "sweep"
    driver = subprocess.Popen([sys.executable, "-m", "pso_payload.run", "-m", "seed=0,1,2,3", *QUICK,
                               "job.record=false", "budget.particles=40", "budget.iterations=40",
                               "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={d}"],
                              cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    seen: dict[int, int] = {}  # every process of the tree ever seen, with its start time (pid reuse)
    try:
        deadline = time.monotonic() + 120
        t_first = None
        while time.monotonic() < deadline and driver.poll() is None:
            now = tree(driver.pid)
            seen.update(now)
            if t_first is None and any(REAPER not in cmdline(p) for p in now):
                t_first = time.monotonic()  # the first worker (or resource tracker) exists
            if t_first is not None and time.monotonic() - t_first >= delay:
                break
            time.sleep(0.01)
        assert driver.poll() is None and t_first is not None, "the sweep never started its workers"
        os.kill(driver.pid, signal.SIGKILL)  # the driver only, not its process group
        driver.wait()
        t_kill = time.monotonic()
        seen.update(tree(driver.pid))
        mark_pids = marked(driver.pid)  # started by the driver, whether our scans saw them or not
        seen.update({p: t for p in mark_pids if (t := start_time(p)) is not None})
        assert any(b"loky" in cmdline(p) or b"joblib" in cmdline(p) for p in seen) or delay == 0.0

        def survivors() -> dict[int, bytes]:
            return {p: cmdline(p)[:80] for p, t in seen.items() if alive(p) and start_time(p) == t}

        while survivors() and time.monotonic() - t_kill < 15:
            time.sleep(0.1)
        left = survivors()
        print(f"driver killed {delay} s after its first worker: {len(seen)} processes, all gone "
              f"{time.monotonic() - t_kill:.2f} s after the kill" if not left else "")
        assert not left, f"{time.monotonic() - t_kill:.1f} s after the kill these still run: {left}"
        assert time.monotonic() - t_kill < 10
        assert not marked(driver.pid), "a process started by the killed driver is still running"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(driver.pid, signal.SIGKILL)
        for p, t in seen.items():
            if alive(p) and start_time(p) == t:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(p, signal.SIGKILL)
