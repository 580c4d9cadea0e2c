"""Simulation stage: plant (§II), obstacles and layouts, IAPF leader (§III.A.1), sliding-mode and
PID control (§III.B-C), the batched closed-loop kernel and fitness (§IV), hover stability.

Numba's on-disk cache (``cache=True``) keys a compiled function on its own source file only: a
kernel that calls a function of another module keeps running the old callee after that module
changed. So the cache directory is keyed on the content of every module of this package
(:func:`kernel_cache_dir`): any change to the simulator's source compiles afresh, and results can
never come from stale machine code. Set before any kernel is decorated; ``NUMBA_CACHE_DIR``, if
set, is the parent directory.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

SOURCES = Path(__file__).resolve().parent


def source_digest(paths=None) -> str:
    """SHA-256 (16 hex) of the names and contents of the simulator's modules (``paths``: default all)."""
    h = hashlib.sha256()
    for p in sorted(paths if paths is not None else SOURCES.glob("*.py")):
        h.update(Path(p).name.encode())
        h.update(Path(p).read_bytes())
    return h.hexdigest()[:16]


def kernel_cache_dir(digest: str | None = None) -> Path:
    """Where numba caches the kernels of this source version."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "pso_payload")
    return Path(base) / f"numba-{digest or source_digest()}"


def _configure_cache() -> None:
    import numba

    numba.config.CACHE_DIR = str(kernel_cache_dir())


_configure_cache()
