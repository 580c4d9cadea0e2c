"""One process per job directory: an exclusive OS file lock on ``<job dir>/.lock`` while a job runs.

``fcntl.flock`` on a lock file that stays in the directory (removing it would let two processes
lock two different inodes). The kernel releases the lock when the holder's file descriptor is
closed, so it dies with its process, whatever kills it (SIGKILL included); no stale lock survives
a crash, and pids are never trusted (reuse, other hosts). On a network file system the lock is as
good as the server's lock support (NFSv4: yes).

A job that finds the lock held by another live process is skipped and reported as ``locked``
(see job.py): the holder writes the outputs. Everything that touches a job's files (resume check,
temp-file cleanup, writing) happens while the lock is held, so any ``.tmp-*`` file found then was
left by a writer that is gone.
"""

from __future__ import annotations

import fcntl
import os
import re
import socket
import time
from pathlib import Path

LOCK = ".lock"


class LockHeld(RuntimeError):
    """Another live process holds the job directory's lock; ``holder``: who ("pid N on host H, config X"),
    ``config_hash``: the config that process works on (None when it did not say)."""

    def __init__(self, message: str, holder: str, config_hash: str | None):
        super().__init__(message)
        self.holder = holder
        self.config_hash = config_hash


def _holder(path: Path) -> str:
    try:
        text = path.read_text().strip()
    except OSError:
        text = ""
    return text or "another process"


def holder_config(text: str) -> str | None:
    """The config hash in a holder text ("pid N on host H, config X"), else None."""
    m = re.search(r", config ([0-9a-f]+)$", text)
    return m.group(1) if m else None


class JobLock:
    """Exclusive lock on a job directory (``with JobLock(d, config_hash).acquire(): ...``).

    ``config_hash``: the config the holder works on, written into the lock file for the others (a job that
    finds the lock held by another config reports itself busy, not run: job.py)."""

    def __init__(self, directory: str | os.PathLike, config_hash: str | None = None):
        self.path = Path(directory) / LOCK
        self.config_hash = config_hash
        self.fd: int | None = None

    @property
    def held(self) -> bool:
        return self.fd is not None

    def acquire(self, wait: float = 1.0) -> "JobLock":
        """Take the lock, retrying for ``wait`` seconds (a runs-table probe holds it for microseconds).

        LockHeld if another process holds it; OSError if the directory is not writable.
        """
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)  # not inherited by child processes (PEP 446)
        deadline = time.monotonic() + wait
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    os.close(fd)
                    who = _holder(self.path)
                    raise LockHeld(f"locked by {who} (a job runs there now)", who, holder_config(who)) from None
                time.sleep(0.05)
        try:  # who holds it, for the messages of others (informational only)
            os.ftruncate(fd, 0)
            note = f", config {self.config_hash}" if self.config_hash else ""
            os.pwrite(fd, f"pid {os.getpid()} on host {socket.gethostname()}{note}\n".encode(), 0)
        except OSError:
            pass
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # releases the lock; the file stays
            self.fd = None

    def __enter__(self) -> "JobLock":
        if not self.held:
            self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def holder(directory: str | os.PathLike) -> str | None:
    """Who holds the lock of ``directory`` now ("pid N on host H[, config X]"), or None if nobody does.

    Probes with a shared non-blocking lock held for microseconds (read-only access suffices);
    JobLock.acquire retries, so a probe never makes a starting job skip.
    """
    path = Path(directory) / LOCK
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return _holder(path)
    except OSError:
        return None
    finally:
        os.close(fd)
    return None
