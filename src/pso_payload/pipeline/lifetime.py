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
whose parent is the raylet; Slurm jobs, on other hosts) are not watched by that thread. The joblib
launcher arms the watch as each loky worker starts (its initializer), not only when a job starts: a
worker still starting or idle when the driver dies ends too (loky alone keeps an idle worker 300 s).

For everything else the driver starts (loky's resource trackers; a local Ray cluster: GCS, raylet,
workers, and Ray's DashboardAgent and RuntimeEnvAgent, which outlive a killed driver), the driver of
a sweep also starts a *reaper* (:func:`start_reaper`, Linux): a small process in its own session that
records the driver's descendants (pid and start time, so a reused pid is never hit) once a second,
checks its parent every ``REAP_WATCH_S``, and when the driver is gone sends SIGTERM, then SIGKILL
after ``REAP_GRACE_S``, to those still alive **and** to every process of the driver's session that
carries the driver's mark in its environment and started after it (:func:`marked`): what the driver
started in the last moments before it died, which no scan had seen yet (issue 24.7).
"""

from __future__ import annotations

import math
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
REAP_POLL_S = 1.0  # [s] between scans of the driver's descendants
REAP_WATCH_S = 0.1  # [s] between checks that the driver lives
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


def _fields(pid: int) -> list[str] | None:
    """The fields of /proc/<pid>/stat after the command name (state is [0]), or None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text[text.rindex(")") + 2:].split()


def _stat(pid: int) -> tuple[int, int] | None:
    """(ppid, start time in clock ticks) of a live, non-zombie process, else None."""
    f = _fields(pid)
    return None if f is None or f[0] in ("Z", "X") else (int(f[1]), int(f[19]))


def identity(pid: int) -> tuple[int, int] | None:
    """(start time in clock ticks, session id) of a live process, else None."""
    f = _fields(pid)
    return None if f is None or f[0] in ("Z", "X") else (int(f[19]), int(f[3]))


def _pids() -> list[int]:
    return [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()]


def descendants(pid: int) -> dict[int, int]:
    """pid -> start time of every live descendant of ``pid``."""
    procs = {q: st for q in _pids() if (st := _stat(q)) is not None}
    out: dict[int, int] = {}
    frontier = {pid}
    while frontier:
        frontier = {q for q, (ppid, _) in procs.items() if ppid in frontier and q not in out}
        out.update({q: procs[q][1] for q in frontier})
    return out


def marked(driver: int, since: int, session: int, host: str | None = None) -> dict[int, int]:
    """pid -> start time of every live process started by the marked ``driver``: the driver's mark
    (``PSO_PAYLOAD_DRIVER=<host>:<driver>``) in its environment, started at or after ``since`` (the driver's
    start, clock ticks: an earlier process of a reused pid is not it) and in the driver's ``session`` (a
    Slurm job on this host inherits the mark but runs in its own session and must outlive the driver)."""
    mark = f"{DRIVER_ENV}={host or socket.gethostname()}:{driver}".encode()
    out: dict[int, int] = {}
    for q in _pids():
        ident = identity(q)
        if ident is None or ident[0] < since or ident[1] != session:
            continue
        try:
            env = Path(f"/proc/{q}/environ").read_bytes()
        except OSError:  # another user's process, or gone
            continue
        if mark in env.split(b"\0"):
            out[q] = ident[0]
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


def _alive(known: dict[int, int]) -> dict[int, int]:
    return {p: t for p, t in known.items() if (st := _stat(p)) is not None and st[1] == t}


def reap(driver: int, since: int, session: int, poll: float = REAP_POLL_S, watch: float = REAP_WATCH_S,
         grace: float = REAP_GRACE_S) -> int:
    """Run in the reaper: follow ``driver`` (our parent; started at ``since`` ticks, in ``session``); when it is
    gone end what it left (its descendants seen and the processes :func:`marked` with it); returns the count."""
    known: dict[int, int] = {}
    me = os.getpid()
    last = -math.inf
    while os.getppid() == driver:
        if time.monotonic() - last >= poll:
            known = _alive({**known, **descendants(driver)})
            last = time.monotonic()
        time.sleep(watch)
    victims = {p: t for p, t in {**known, **marked(driver, since, session)}.items() if p != me}
    if not signal_same(victims, signal.SIGTERM):
        return 0
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline and _alive(victims):
        late = {p: t for p, t in marked(driver, since, session).items() if p != me and p not in victims}
        signal_same(late, signal.SIGTERM)  # started while the others were ending
        victims.update(late)
        time.sleep(0.1)
    signal_same(victims, signal.SIGKILL)  # loky's resource trackers ignore SIGTERM (they end at EOF)
    return len(victims)


def start_reaper() -> subprocess.Popen | None:
    """Start the reaper of this process (the sweep's driver) once; None where /proc is missing."""
    global _reaper
    ident = identity(os.getpid()) if Path("/proc/self/stat").exists() else None
    if _reaper is not None or ident is None:
        return _reaper
    _reaper = subprocess.Popen([sys.executable, "-m", __name__, "reap", str(os.getpid()), *map(str, ident)],
                               stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True, close_fds=True)
    return _reaper


if __name__ == "__main__":  # python -m pso_payload.pipeline.lifetime reap <driver pid> <its start ticks> <its session>
    if len(sys.argv) == 5 and sys.argv[1] == "reap" and all(a.isdigit() for a in sys.argv[2:]):
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C of the sweep is for the driver
        reap(*map(int, sys.argv[2:]))


# --------------------------------------------------------------------------- SIGTERM in the driver

_TERMINATE = threading.Event()  # set by the driver's SIGTERM handler (pipeline/run.py), this process only


class TerminationRequested(KeyboardInterrupt):
    """What a SIGTERM handler raises: caught by every ``except KeyboardInterrupt`` (the launchers stop their
    workers as on Ctrl-C), but not a plain KeyboardInterrupt. CPython sets a process-wide flag when an exception
    whose type *is* KeyboardInterrupt leaves code run by ``exec``/``eval`` of a string (dataclasses, attrs and
    numba generate code that way at import and compile time), and a ``python -m`` process whose flag is set kills
    itself with SIGINT at exit, whatever ``SystemExit`` code it raised: a SIGTERM that lands while such code runs
    would end the driver by SIGINT (-2) instead of 143 after its summary. The flag compares the exact type, so a
    subclass never sets it (test_processes: test_a_sigterm_inside_generated_code_still_exits_143)."""


def request_termination() -> None:
    """Mark this process as asked to stop (SIGTERM): :func:`check_termination` then raises at a safe point."""
    _TERMINATE.set()


def check_termination() -> None:
    """TerminationRequested (a KeyboardInterrupt) if SIGTERM was received. The handler raises at once too, but
    an exception raised while Python runs inside a C callback (numba's compiler notifying its object cache,
    through ctypes) is printed and dropped; the job calls this once per optimiser iteration, so the stop is
    never lost."""
    if _TERMINATE.is_set():
        raise TerminationRequested
