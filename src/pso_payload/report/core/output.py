"""Writing a report directory all at once: readers see the old report or the new one, never a mix."""
from __future__ import annotations

import contextlib
import fcntl
import os
import re
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def stale_leftovers(out: Path) -> list[Path]:
    """``.tmp-<name>-<pid>`` / ``.old-<name>-<pid>`` beside ``out`` whose process is gone (a killed build)."""
    pattern = re.compile(rf"\.(tmp|old)-{re.escape(out.name)}-(\d+)")
    return [p for p in out.parent.iterdir() if (m := pattern.fullmatch(p.name)) and not _alive(int(m.group(2)))]


@contextmanager
def _swap_lock(parent: Path) -> Iterator[None]:
    """An exclusive flock on the parent directory: one report swap at a time (concurrent builds of one ``out``)."""
    fd = os.open(parent, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextmanager
def atomic_dir(out: str | os.PathLike) -> Iterator[Path]:
    """Yield an empty ``.tmp-<name>-<pid>`` directory beside ``out``; on a normal exit it replaces ``out``.

    The old report is renamed away and the new one renamed into place (two renames on one file
    system, under a lock on the parent directory so concurrent builds swap one after the other),
    then the old one is removed. On an exception nothing is replaced and the temporary directory is
    removed, so a failed build leaves the previous report as it was. What a killed build left
    (its process is gone) is removed first."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for p in stale_leftovers(out):
        shutil.rmtree(p, ignore_errors=True)
    tmp = out.parent / f".tmp-{out.name}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        yield tmp
        old = out.parent / f".old-{out.name}-{os.getpid()}"
        with _swap_lock(out.parent):
            if out.exists():
                os.replace(out, old)
            os.replace(tmp, out)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        with contextlib.suppress(OSError):
            shutil.rmtree(tmp, ignore_errors=True)
