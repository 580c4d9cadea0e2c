"""Writing a report directory all at once: readers see the old report or the new one, never a mix."""
from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_dir(out: str | os.PathLike) -> Iterator[Path]:
    """Yield an empty ``.tmp-<name>-<pid>`` directory beside ``out``; on a normal exit it replaces ``out``.

    The old report is renamed away and the new one renamed into place (two renames on one file
    system), then the old one is removed. On an exception nothing is replaced and the temporary
    directory is removed, so a failed build leaves the previous report as it was."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".tmp-{out.name}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        yield tmp
        old = out.parent / f".old-{out.name}-{os.getpid()}"
        if out.exists():
            os.replace(out, old)
        os.replace(tmp, out)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
