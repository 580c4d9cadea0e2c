"""The manifest of a job: ``manifest.json``, written last, the job's completion marker.

It lists every output file of a finished job (``summary.json`` included) with its size in bytes
and its SHA-256::

    {"version": 1, "config_hash": "...", "files": {"summary.json": {"size": 1234, "sha256": "..."}, ...}}

A job directory is complete exactly when its manifest exists, parses, and every file it lists
(plus every file the reader requires) exists with that size and that hash. Resume (job.py), the
runs table (runs.py) and the report (report/inputs.py) all ask :func:`check`, which returns every
problem it finds (not only the first), so a truncated file, flipped bytes, a replaced summary or a
job killed before its manifest was written are all named. ``.hydra/`` and the job log are not in
the manifest: Hydra rewrites and appends to them on every launch.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from . import tracking as tk

VERSION = 1
_CHUNK = 1 << 20


def file_entry(path: str | os.PathLike) -> dict:
    """{"size": bytes, "sha256": hex digest} of one file."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        while block := f.read(_CHUNK):
            h.update(block)
            size += len(block)
    return {"size": size, "sha256": h.hexdigest()}


def write(out_dir: str | os.PathLike, names, config_hash: str | None) -> dict:
    """Hash ``names`` (files in ``out_dir``) and write ``manifest.json`` atomically; returns it.

    Call it last: until it is in place the job is incomplete.
    """
    out_dir = Path(out_dir)
    manifest = {"version": VERSION, "config_hash": config_hash,
                "files": {name: file_entry(out_dir / name) for name in sorted(set(names))}}
    tk.write_json(out_dir / tk.MANIFEST, manifest)
    return manifest


def read(out_dir: str | os.PathLike) -> dict:
    """The manifest of ``out_dir``; ValueError (with the reason) if it is absent or malformed."""
    path = Path(out_dir) / tk.MANIFEST
    if not path.is_file():
        raise ValueError(f"{tk.MANIFEST}: missing (the job did not finish, or was written before manifests existed)")
    try:
        m = tk.read_json(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{tk.MANIFEST}: unreadable ({type(exc).__name__}: {exc})") from None
    files = m.get("files") if isinstance(m, dict) else None
    if not isinstance(files, dict) or not all(isinstance(v, dict) for v in files.values()):
        raise ValueError(f"{tk.MANIFEST}: not a manifest (needs an object 'files' of name -> size, sha256)")
    return m


def check(out_dir: str | os.PathLike, required=()) -> list[str]:
    """Every problem with the job in ``out_dir`` (empty list = complete and intact).

    ``required``: file names that must be in the manifest (``summary.json`` always is).
    """
    out_dir = Path(out_dir)
    try:
        files = read(out_dir)["files"]
    except ValueError as exc:
        return [str(exc)]
    problems = [f"{name}: not in the manifest" for name in dict.fromkeys([tk.SUMMARY, *required]) if name not in files]
    for name, entry in sorted(files.items()):
        if Path(name).name != name or name in ("", ".", ".."):
            problems.append(f"{name!r}: not a file name (manifest tampered with)")
            continue
        path = out_dir / name
        if not path.is_file():
            problems.append(f"{name}: missing")
            continue
        size = path.stat().st_size
        if size != entry.get("size"):
            problems.append(f"{name}: {size} bytes, the manifest says {entry.get('size')} (truncated or replaced)")
        elif file_entry(path)["sha256"] != entry.get("sha256"):
            problems.append(f"{name}: SHA-256 differs from the manifest (content changed)")
    return problems


def complete_summaries(roots) -> list[tuple[Path, dict]]:
    """(job directory, its summary) for every job under ``roots`` that is complete: summary.json says so, has
    the best gains, and the manifest matches every file (:func:`check`). Temporary directories are skipped;
    FileNotFoundError names a root that does not exist."""
    found = []
    for root in map(Path, roots):
        if not root.is_dir():
            raise FileNotFoundError(f"no such directory: {root}")
        for p in sorted(root.rglob(tk.SUMMARY)):
            if any(part.startswith(tk.TMP_PREFIX) for part in p.parts):
                continue
            try:
                s = tk.read_json(p)
            except (OSError, ValueError):
                continue
            if isinstance(s, dict) and s.get("complete") is True and isinstance(s.get("gains"), dict) \
                    and not check(p.parent):
                found.append((p.parent, s))
    return found


def complete_jobs(roots) -> list[Path]:
    """The directories of :func:`complete_summaries`."""
    return [d for d, _ in complete_summaries(roots)]
