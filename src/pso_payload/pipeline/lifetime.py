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
whose parent is the raylet; Slurm jobs, on other hosts) are not watched: Ray and Slurm manage
their own workers (docs/pipeline.md, Reliability).
"""

from __future__ import annotations

import os
import socket
import threading

DRIVER_ENV = "PSO_PAYLOAD_DRIVER"
POLL_S = 0.25
EXIT_CODE = 70

_armed = False
_lock = threading.Lock()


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
    import time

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
