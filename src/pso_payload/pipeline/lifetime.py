"""Job processes end with the sweep's driver: no worker outlives a killed ``python -m pso_payload.run``.

The driver (the process that runs the Hydra sweep) marks itself in the environment
(``PSO_PAYLOAD_DRIVER=<host>:<pid>``, set by the ``hooks.DriverMark`` callback before any job is
launched); worker processes it starts inherit the mark. A job that runs in a *direct child* of the
marked driver on the same host (the joblib/loky workers, submitit's local processes) starts a
daemon thread that polls ``os.getppid()``: when the driver dies, the kernel re-parents the worker,
the parent pid changes, and the thread ends the process at once (``os._exit``). Its job lock is
released by the kernel and its half-written job has no manifest, so resume redoes it. The parent
pid is compared, not the driver's pid, so pid reuse cannot fool it.

Jobs in the driver itself (basic launcher) and jobs whose parent is not the driver (Ray workers,
whose parent is the raylet; Slurm jobs, on other hosts) are not watched by that thread. For what
the driver starts indirectly (a local Ray cluster: GCS, raylet, workers, and Ray's DashboardAgent
and RuntimeEnvAgent, which outlive a killed driver), the driver of a sweep also starts a *reaper*
(:func:`start_reaper`, Linux): a small process in its own session that records the driver's
descendants (pid and start time, so a reused pid is never hit) once a second and, when the driver
is gone, sends SIGTERM, then SIGKILL after ``REAP_GRACE_S``, to those still alive.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

DRIVER_ENV = "PSO_PAYLOAD_DRIVER"
POLL_S = 0.25
EXIT_CODE = 70
REAP_POLL_S = 1.0
REAP_GRACE_S = 3.0

_armed = False
_lock = threading.Lock()
_reaper: subprocess.Popen | None = None  # held so it is not collected while it runs


def mark_driver() -> None:
    """Mark this process as the driver of a sweep (inherited by the workers it starts)."""
    os.environ[DRIVER_ENV] = f"{socket.gethostname()}:{os.getpid()}"


def driver_pid() -> int | None:
    """The pid of the marked driver if it runs on this host, else None."""
    host, _, pid = os.environ.get(DRIVER_ENV, "").rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return None
    return int(pid)


def _watch(parent: int, poll: float) -> None:
    while True:
        time.sleep(poll)
        if os.getppid() != parent:
            try:
                os.write(2, f"pso_payload: the sweep's driver (pid {parent}) is gone; ending worker {os.getpid()} "
                            "(its unfinished job has no manifest and is redone on resume)\n".encode())
            finally:
                os._exit(EXIT_CODE)


def watch_parent(poll: float = POLL_S) -> bool:
    """End this process when its parent, the marked driver, dies; True if the watch runs (idempotent)."""
    global _armed
    with _lock:
        if _armed:
            return True
        parent = os.getppid()
        if driver_pid() != parent or parent == 1 or os.name != "posix":
            return False
        threading.Thread(target=_watch, args=(parent, poll), name="pso_payload-parent-watch", daemon=True).start()
        _armed = True
        return True


# --------------------------------------------------------------------------- reaper (Linux /proc)


def _stat(pid: int) -> tuple[int, int] | None:
    """(ppid, start time in clock ticks) of a live, non-zombie process, else None."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return None if fields[0] in ("Z", "X") else (int(fields[1]), int(fields[19]))


def descendants(pid: int) -> dict[int, int]:
    """pid -> start time of every live descendant of ``pid``."""
    procs = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit() and (st := _stat(int(p.name))) is not None:
            procs[int(p.name)] = st
    out: dict[int, int] = {}
    frontier = {pid}
    while frontier:
        frontier = {q for q, (ppid, _) in procs.items() if ppid in frontier and q not in out}
        out.update({q: procs[q][1] for q in frontier})
    return out


def signal_same(known: dict[int, int], sig: int) -> int:
    """Send ``sig`` to every pid of ``known`` (pid -> start time) that is still that process; returns the count."""
    hit = 0
    for pid, start in known.items():
        st = _stat(pid)
        if st is not None and st[1] == start:  # the same process, not a reused pid
            try:
                os.kill(pid, sig)
                hit += 1
            except OSError:
                pass
    return hit


def reap(driver: int, poll: float = REAP_POLL_S, grace: float = REAP_GRACE_S) -> int:
    """Run in the reaper: follow ``driver`` (our parent); when it is gone end what it left; returns the count."""
    known: dict[int, int] = {}
    me = os.getpid()
    while os.getppid() == driver:
        known.update({p: t for p, t in descendants(driver).items() if p != me})
        known = {p: t for p, t in known.items() if (st := _stat(p)) is not None and st[1] == t}
        time.sleep(poll)
    if not signal_same(known, signal.SIGTERM):
        return 0
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline and any((st := _stat(p)) is not None and st[1] == t for p, t in known.items()):
        time.sleep(0.1)
    signal_same(known, signal.SIGKILL)
    return len(known)


def start_reaper() -> subprocess.Popen | None:
    """Start the reaper of this process (the sweep's driver) once; None where /proc is missing."""
    global _reaper
    if _reaper is not None or not Path("/proc/self/stat").exists():
        return _reaper
    _reaper = subprocess.Popen([sys.executable, "-m", __name__, "reap", str(os.getpid())], stdin=subprocess.DEVNULL,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
                               close_fds=True)
    return _reaper


if __name__ == "__main__":  # python -m pso_payload.pipeline.lifetime reap <driver pid>
    if len(sys.argv) == 3 and sys.argv[1] == "reap" and sys.argv[2].isdigit():
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C of the sweep is for the driver
        reap(int(sys.argv[2]))
