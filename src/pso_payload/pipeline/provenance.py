"""Which code produced a result: the git commit of the source tree the package comes from.

* Imported from a git checkout (editable install, ``PYTHONPATH=src``): its ``HEAD``, with
  ``-dirty`` when tracked code or configs (``src/``, ``conf/``, ``pyproject.toml``) differ from it.
* Installed from a checkout (``pip install .``, a wheel): the commit recorded at build time in
  the package file ``BUILD_COMMIT`` (written by ``setup.py``'s ``build_py`` with the same rule).
* Otherwise unknown (None; reports say "unknown").

Light (no third-party import): ``setup.py`` loads this file by path, without the package.
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

BUILD_COMMIT = "BUILD_COMMIT"  # file name inside the installed package
PACKAGE_DIR = Path(__file__).resolve().parent.parent


def _git(root: Path, *args: str) -> str | None:
    try:
        p = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return p.stdout.strip() if p.returncode == 0 else None


def checkout_commit(start: Path) -> str | None:
    """``HEAD`` (plus ``-dirty``) of the pso-payload git checkout holding ``start``, else None."""
    top = _git(start, "rev-parse", "--show-toplevel")
    if not top:
        return None
    root = Path(top)
    try:
        if "pso-payload" not in (root / "pyproject.toml").read_text():
            return None  # an unrelated repository around an installed copy
    except OSError:
        return None
    head = _git(root, "rev-parse", "HEAD")
    if not head:
        return None
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no", "--", "src", "conf", "pyproject.toml")
    return head + ("-dirty" if dirty else "")


def build_commit(package_dir: Path = PACKAGE_DIR) -> str | None:
    """The commit recorded when this installed copy was built, else None."""
    try:
        text = (package_dir / BUILD_COMMIT).read_text().strip()
    except OSError:
        return None
    return text or None


@functools.lru_cache(maxsize=1)
def source_commit() -> str | None:
    """The commit of the code running now (see the module docstring), else None."""
    return checkout_commit(PACKAGE_DIR) or build_commit()
