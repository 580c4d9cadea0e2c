"""Processes end with the sweep (issue 14, item 8) and a sweep runs on an existing Ray cluster (issue 11,
item 4): a SIGKILLed joblib driver leaves no worker behind and no job that looks complete; a cluster
started here (``ray start --head``, loopback only) runs a 2-job sweep through ``hydra/launcher=ray_cluster``
with Parquet identical to the basic launcher, and stopping it leaves no process."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.pipeline import locks
from pso_payload.pipeline import runs as R
from pso_payload.pipeline.jobdir import OUTPUTS, RECORDING, check_manifest, read_summary

QUICK = ["experiment=quick", "job.progress=false"]


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, ppid, session id) of a live process, None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return fields[0], int(fields[1]), int(fields[3])


def alive(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")


def processes() -> dict[int, tuple[str, int, int]]:
    out = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit() and (st := _stat(int(p.name))) is not None:
            out[int(p.name)] = st
    return out


def descendants(pid: int) -> set[int]:
    procs = processes()
    found, frontier = set(), {pid}
    while frontier:
        frontier = {q for q, (_, ppid, _) in procs.items() if ppid in frontier} - found
        found |= frontier
    return found


def snapshot(root: Path) -> dict:
    return {str(p): (p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*") if p.is_file()}


LAUNCHERS = {
    "joblib": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
    "ray_local": ["hydra/launcher=ray_local", "hydra.launcher.ray.init.num_cpus=2"],
}
# Ray binds its servers to the loopback interface only with this (it then takes 127.0.0.1 as the node IP)
RAY_LOOPBACK = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_AUTH_MODE": "disabled", "RAY_USAGE_STATS_ENABLED": "0"}


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc (Linux)")
@pytest.mark.parametrize("launcher", list(LAUNCHERS))
def test_killed_driver_leaves_no_process_and_no_job_that_looks_complete(tmp_path, launcher):
    if launcher == "ray_local":
        pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="extra [ray] not installed")
    d = tmp_path / "sweep"
    names = [f"budget.iterations=40,budget.particles=40,seed={i}" for i in range(4)]  # long jobs: killed mid-job
    driver = subprocess.Popen([sys.executable, "-m", "pso_payload.run", "-m", "seed=0,1,2,3", *QUICK,
                               "job.record=false", "budget.particles=40", "budget.iterations=40", *LAUNCHERS[launcher],
                               f"hydra.sweep.dir={d}"], cwd=tmp_path, env={**os.environ, **RAY_LOOPBACK},
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and driver.poll() is None:
            holders = [locks.holder(d / n) for n in names[:2]]
            if all(holders):  # both workers are inside a job (they hold its lock)
                break
            time.sleep(0.05)
        assert driver.poll() is None and all(holders), "the workers never started their jobs"
        time.sleep(0.5)  # the reaper has seen the whole tree
        workers = descendants(driver.pid)
        held_by = {int(h.split()[1]) for h in holders}
        assert held_by <= workers and driver.pid not in held_by  # the jobs run in the workers, not in the driver
        os.kill(driver.pid, signal.SIGKILL)  # the driver only, not its process group
        driver.wait()
        t_kill = time.monotonic()
        while any(alive(p) for p in workers) and time.monotonic() - t_kill < 15:
            time.sleep(0.05)
        left = {p: Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ").strip()[:60] for p in workers
                if alive(p)}
        assert not left, f"processes outlived the driver: {left}"
        assert time.monotonic() - t_kill < 8  # worker watch: < 1 s; reaper (Ray's agents): poll 1 s + grace 3 s
        before = snapshot(d)
        time.sleep(1.0)
        assert snapshot(d) == before  # nobody writes after the driver died
        table = R.runs_table([d]).set_index("job")
        for n in names[:2]:  # the interrupted jobs: recognised as incomplete everywhere, locks released
            assert check_manifest(d / n, OUTPUTS) != [] and locks.holder(d / n) is None
            assert table.loc[n, "status"] == "incomplete" and table.loc[n, "complete"] == False  # noqa: E712
            assert J.completed_summary(d / n, "any", record=False) is None
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(driver.pid, signal.SIGKILL)
        for p in descendants(driver.pid) if driver.poll() is None else ():
            with contextlib.suppress(ProcessLookupError):
                os.kill(p, signal.SIGKILL)


def test_the_reaper_never_signals_a_reused_pid():
    from pso_payload.pipeline import lifetime

    p = subprocess.Popen(["sleep", "30"])
    try:
        start = lifetime.descendants(os.getpid())[p.pid]
        assert lifetime.signal_same({p.pid: start + 1}, signal.SIGTERM) == 0 and alive(p.pid)  # another start time
        assert lifetime.signal_same({p.pid: start}, signal.SIGTERM) == 1
        assert p.wait(timeout=10) == -signal.SIGTERM
    finally:
        p.kill()


# --------------------------------------------------------------------------- an existing Ray cluster


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port: int, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.2)
    return False


def cluster_processes(session: int, temp_dir: str) -> list[int]:
    """Processes of the test's cluster: in the session of `ray start`, or naming its temp dir."""
    out = []
    for pid, (state, _, sid) in processes().items():
        if state in ("Z", "X") or pid == os.getpid():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if sid == session or temp_dir in cmd:
            out.append(pid)
    return out


def test_ray_cluster_launcher_attaches_to_an_existing_cluster(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="extra [ray] (hydra-ray-launcher) not installed")
    ray = shutil.which("ray") or pytest.skip("no `ray` command")
    port = free_port()
    temp_dir = tempfile.mkdtemp(prefix="rayt", dir="/tmp")  # short: Ray's socket paths are length-limited
    # loopback only (RAY_LOOPBACK; otherwise Ray resolves 127.0.0.1 to the external address and binds all interfaces)
    env = {**os.environ, **RAY_LOOPBACK, "RAY_DEDUP_LOGS": "0"}
    head = subprocess.Popen([ray, "start", "--head", "--block", f"--port={port}", "--num-cpus=2",
                             "--node-ip-address=127.0.0.1", "--include-dashboard=false", f"--temp-dir={temp_dir}",
                             "--disable-usage-stats"], env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        b = tmp_path / "basic"  # the reference while the cluster starts: the same jobs, in this process
        for v in ("classic", "tviw"):
            assert J.run_job(C.compose([*QUICK, f"variant={v}"]), b / f"variant={v}").complete
        assert wait_port(port, 60), "the Ray head did not come up"
        d = tmp_path / "ray"
        args = ["-m", "variant=classic,tviw", *QUICK, "hydra/launcher=ray_cluster", f"hydra.sweep.dir={d}"]
        p = subprocess.run([sys.executable, "-m", "pso_payload.run", *args], cwd=tmp_path, capture_output=True,
                           text=True, timeout=300, env={**env, "RAY_ADDRESS": f"127.0.0.1:{port}"})
        assert p.returncode == 0, p.stderr[-3000:]
        assert f"Connecting to existing Ray cluster at address: 127.0.0.1:{port}" in p.stdout + p.stderr
        for name in ("variant=classic", "variant=tviw"):
            assert check_manifest(d / name, (*OUTPUTS, RECORDING)) == []
            assert read_summary(d / name).config_hash == read_summary(b / name).config_hash
            assert "numba thread(s) (OMP_NUM_THREADS)" in (d / name / "pso_payload.log").read_text()  # 1 CPU a job
            for f in OUTPUTS:
                assert (d / name / f).read_bytes() == (b / name / f).read_bytes(), (name, f)
    finally:
        # `ray stop` for this cluster only (`ray stop` ends every Ray process on the machine): SIGTERM to
        # `ray start --block`, which stops the processes it started
        head.terminate()
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
        deadline = time.monotonic() + 20
        while (left := cluster_processes(head.pid, temp_dir)) and time.monotonic() < deadline:
            time.sleep(0.2)
        for pid in left:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        shutil.rmtree(temp_dir, ignore_errors=True)
    assert not left, f"cluster processes left behind: {left}"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc (Linux)")
@pytest.mark.parametrize("launcher", ["basic", "joblib"])
def test_sigterm_is_handled_like_ctrl_c_and_prints_the_summary(tmp_path, launcher):
    """SIGTERM to the driver (issue 24.8): the summary is printed, the interrupted jobs are incomplete, exit 143."""
    d = tmp_path / "sweep"
    names = [f"budget.iterations=40,budget.particles=40,seed={i}" for i in range(2)]
    extra = LAUNCHERS["joblib"] if launcher == "joblib" else []
    driver = subprocess.Popen([sys.executable, "-m", "pso_payload.run", "-m", "seed=0,1", *QUICK, "job.record=false",
                               "budget.particles=40", "budget.iterations=40", *extra, f"hydra.sweep.dir={d}"],
                              cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and driver.poll() is None and not locks.holder(d / names[0]):
            time.sleep(0.05)
        assert driver.poll() is None and locks.holder(d / names[0]), "the first job never started"
        time.sleep(0.5)
        workers = descendants(driver.pid)
        os.kill(driver.pid, signal.SIGTERM)  # the driver only, not its process group (one signal: it must not be lost)
        try:
            out, err = driver.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            os.killpg(driver.pid, signal.SIGKILL)
            out, err = driver.communicate()
            raise AssertionError(f"the driver did not stop after SIGTERM:\n{err[-3000:]}") from None
        assert driver.returncode == 143, err[-2000:]
        assert "terminated (SIGTERM)" in err and "Traceback" not in out
        assert "== pso_payload.run: sweep" in out and "incomplete" in out.split("== pso_payload.run:")[1]
        deadline = time.monotonic() + 15
        while any(alive(p) for p in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(p) for p in workers), "a worker outlived the terminated driver"
        assert check_manifest(d / names[0], OUTPUTS) != [] and locks.holder(d / names[0]) is None
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(driver.pid, signal.SIGKILL)


PROBE = """
import os, signal, sys
from pso_payload.pipeline.run import Terminated

handler = Terminated() if sys.argv[1] == "driver" else (lambda signum, frame: (_ for _ in ()).throw(KeyboardInterrupt))
signal.signal(signal.SIGTERM, handler)
try:  # generated code (as dataclasses, attrs and numba run it) is running when the signal lands
    exec("import os, signal\\nos.kill(os.getpid(), signal.SIGTERM)\\nfor _ in range(10 ** 7): pass")
except KeyboardInterrupt:
    print("handled", flush=True)
raise SystemExit(143)
"""


@pytest.mark.parametrize("handler", ["driver", "plain KeyboardInterrupt"])
def test_a_sigterm_inside_generated_code_still_exits_143(tmp_path, handler):
    """The driver's SIGTERM handler raises a KeyboardInterrupt subclass (lifetime.TerminationRequested): a plain
    KeyboardInterrupt that leaves exec'd code makes a ``python -m`` process exit by SIGINT after it handled the
    exception and raised SystemExit(143) (the flake of test_sigterm_is_handled_like_ctrl_c_and_prints_the_summary
    once a job started ~1 s sooner); the plain case shows the probe reaches that path."""
    (tmp_path / "sigterm_probe.py").write_text(PROBE)
    p = subprocess.run([sys.executable, "-m", "sigterm_probe", handler.split()[0]], cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    assert p.stdout.strip() == "handled", p.stderr[-2000:]
    assert p.returncode == (143 if handler == "driver" else -signal.SIGINT), p.stderr[-2000:]


def _kill_holder(d: Path, name: str, times: int, driver: subprocess.Popen, deadline: float) -> list[int]:
    """SIGKILL the process holding job ``name``'s lock (a joblib worker), ``times`` times; the pids killed."""
    killed: list[int] = []
    while len(killed) < times and time.monotonic() < deadline and driver.poll() is None:
        m = re.match(r"pid (\d+)", locks.holder(d / name) or "")  # the holder's text may still be being written
        pid = int(m.group(1)) if m else None
        if pid and pid not in killed and pid != driver.pid:  # inside the job: it holds the job's lock
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            killed.append(pid)
        time.sleep(0.01)
    return killed


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc (Linux)")
@pytest.mark.parametrize("kills", [1, 2])
def test_a_killed_joblib_worker_costs_only_its_own_job(tmp_path, kills):
    """kill -9 of the worker running one job (issue 24.6): once, the job is run again alone and completes; twice,
    it is recorded as failed (WorkerLost). Every other job completes, the summary is printed."""
    d = tmp_path / "sweep"
    names = [f"budget.iterations=6,budget.particles=20,seed={i}" for i in range(3)]
    driver = subprocess.Popen([sys.executable, "-m", "pso_payload.run", "-m", "seed=0,1,2", *QUICK, "job.record=false",
                               "budget.particles=20", "budget.iterations=6", *LAUNCHERS["joblib"],
                               f"hydra.sweep.dir={d}"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, start_new_session=True)
    try:
        killed = _kill_holder(d, names[0], kills, driver, time.monotonic() + 240)
        out, err = driver.communicate(timeout=300)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(driver.pid, signal.SIGKILL)
    assert len(killed) == kills, err[-3000:]
    for n in names[1:]:  # the other jobs, the one in flight beside it included
        assert check_manifest(d / n, OUTPUTS) == [], err[-3000:]
    s0 = read_summary(d / names[0])
    summary = out[out.index("== pso_payload.run: sweep"):]
    if kills == 1:
        assert driver.returncode == 0 and s0.complete and check_manifest(d / names[0], OUTPUTS) == []
        assert "3 job(s)" in summary and "failed" not in summary
    else:
        assert driver.returncode == 1 and s0.status == "failed" and "WorkerLost" in s0.error
        assert "failed (1):" in summary and "its worker process died" in summary
        assert f"1 of 3 job(s) failed: {names[0]} (failed)" in err


def test_a_sigterm_dropped_inside_a_c_callback_still_stops_the_job():
    """The driver's SIGTERM sets a flag the job checks every iteration (lifetime.check_termination): an interrupt
    that a ctypes callback printed and dropped (numba compiling) is raised again at the next iteration."""
    from pso_payload.pipeline import lifetime

    lifetime.check_termination()  # nothing requested: no exception
    lifetime.request_termination()
    try:
        with pytest.raises(KeyboardInterrupt):
            lifetime.check_termination()
    finally:
        lifetime._TERMINATE.clear()  # noqa: SLF001 (this process's flag, reset for the other tests)
