"""Numba's on-disk cache of the flight kernels: keyed on their whole source, never beside the sources,
never loaded unchecked.

Numba (``cache=True``) keys a compiled function on its own source file only, so a kernel whose
callee in another module changed runs the old machine code; when its cache directory is not
writable it silently caches next to the sources (``__pycache__``, again keyed per file); and it
loads an entry without checking it (a truncated one raises ``UnpicklingError`` in every process,
flipped bytes abort the process inside LLVM). :func:`configure`, called by ``sim/__init__.py``
before any kernel is decorated, rules out all three:

* the directory is named after :func:`cache_key`: the names and contents of every module of the
  kernel source closure (:func:`source_closure`), the Python, numba, llvmlite and numpy versions
  and the CPU numba compiles for, so any change compiles afresh;
* it must pass a write test before use: ``$NUMBA_CACHE_DIR`` (default ``~/.cache/pso_payload``)
  ``/numba-<key>``, else ``$TMPDIR`` (default ``/tmp``) ``/pso_payload-<uid>/numba-<key>``, else
  caching is off; one line on stderr says so when the first is not used;
* :class:`KernelLocator`, first in numba's list of cache locators, answers for every function
  of the closure, so numba never falls back to a directory of its own choice;
* numba adds a signature to a kernel's entry by reading the index, picking the first free data-file number,
  writing the index, then the data (``IndexDataCacheFile.save``), with no lock: two processes compiling two
  new signatures of one kernel at once could both pick number k, and the index of one could end up pointing
  at the other's machine code, which numba loads for the wrong argument types without a check.
  :func:`_save_locked` holds an exclusive ``flock`` on ``<index>.lock`` around that whole step, so the
  savers take turns and each signature gets its own data file;
* every entry (``.nbi`` index, ``.nbc`` data) gets a SHA-256 sidecar (``<entry>.sha256``) as soon
  as numba has written it (:func:`_open_for_write_sealed`; :func:`seal` again after a kernel's first
  call, see :func:`compiling`, and at exit); before numba reads an entry, it is checked against its
  sidecar and, without a matching one, deleted (:func:`check_entry`, patched into numba's index and data
  readers; one line on stderr when a sealed entry no longer matches), so it is compiled again. Only
  what a process loads is read: checking the whole cache (~840 files, ~37 MB after the test suite) at
  every start cost ~0.2 s a process. Sealing at once matters: a process that compiles a new
  signature rewrites the index; left unsealed until it exits, every process started meanwhile
  dropped that index and compiled every kernel again (about COMPILE_SECONDS each).
"""

from __future__ import annotations

import ast
import atexit
import contextlib
import fcntl
import hashlib
import importlib
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import llvmlite
import llvmlite.binding as llvm
import numba
import numpy
from numba.core import caching
from numba.core.dispatcher import Dispatcher

SIM_DIR = Path(__file__).resolve().parent
ENTRY_SUFFIXES = (".nbi", ".nbc")
SEAL_SUFFIX = ".sha256"
# wall time of the first closed-loop batch on an empty cache (fly_batch and every callee compiled,
# 1 thread), measured on the 2-core development machine (numba 0.68.1): 37.1 s at a load average of
# 2.8; 81.1 and 86.6 s at 7 (other work sharing the 2 cores)
COMPILE_SECONDS = 40


@dataclass
class CacheState:
    """Where this process caches its kernels (``directory`` None: caching off)."""

    key: str = ""
    directory: Path | None = None
    closure: frozenset = field(default_factory=frozenset)
    # entry path -> (inode, size, mtime_ns) when this process last found or wrote its sidecar matching it: seal
    # skips an entry whose stat is unchanged (numba replaces a file to change it, so its stat changes too)
    matched: dict = field(default_factory=dict)
    started_ns: int = field(default_factory=time.time_ns)  # entries older than this and unsealed: not vouched for


STATE = CacheState()


def _module_file(top: Path, parts: list[str]) -> Path | None:
    """The source file of module ``parts`` (e.g. ["pso_payload", "sim", "plant"]) under ``top``, if it is there."""
    base = top.joinpath(*parts)
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _imported_files(path: Path, top: Path) -> list[Path]:
    """Source files under ``top`` that ``path`` imports (module-level or in functions)."""
    package = list(path.relative_to(top).with_suffix("").parts)
    package = package[:-1]  # the module's package (for __init__.py the package itself)
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            mods = [a.name.split(".") for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = base + (node.module.split(".") if node.module else [])
            mods = [mod] + [mod + [a.name] for a in node.names]  # ``from . import plant`` imports a module
        else:
            continue
        found += [f for f in (_module_file(top, m) for m in mods if m) if f is not None]
    return found


def source_closure(sim_dir: Path = SIM_DIR) -> list[Path]:
    """Every module the kernels can reach: the modules of ``sim_dir`` and, transitively, every module
    of the same source tree that one of them imports."""
    top = sim_dir.parent.parent
    todo = sorted(sim_dir.glob("*.py"))
    seen: set[Path] = set()
    while todo:
        p = todo.pop().resolve()
        if p not in seen:
            seen.add(p)
            todo += _imported_files(p, top)
    return sorted(seen)


def toolchain() -> tuple:
    """What else the machine code depends on: Python, numba, llvmlite, numpy, the target CPU."""
    cpu = numba.config.CPU_NAME or llvm.get_host_cpu_name()
    features = numba.config.CPU_FEATURES or llvm.get_host_cpu_features().flatten()
    return sys.version, numba.__version__, llvmlite.__version__, numpy.__version__, cpu, features


def cache_key(paths=None, top: Path | None = None) -> str:
    """SHA-256 (16 hex) of the closure's module names (relative to ``top``) and contents, and the toolchain."""
    paths = sorted(Path(p).resolve() for p in (paths if paths is not None else source_closure()))
    top = top or SIM_DIR.parent.parent
    h = hashlib.sha256()
    for p in paths:
        h.update(p.relative_to(top).as_posix().encode() if p.is_relative_to(top) else p.name.encode())
        h.update(b"\0" + p.read_bytes() + b"\0")
    h.update(repr(toolchain()).encode())
    return h.hexdigest()[:16]


def candidate_dirs(key: str) -> list[Path]:
    """The cache directories to try, in order: the user's (or ``NUMBA_CACHE_DIR``), then a private one in the temp dir."""
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(home, "pso_payload")
    tmp = Path(os.environ.get("TMPDIR") or "/tmp") / f"pso_payload-{os.getuid()}"
    return [Path(base) / f"numba-{key}", tmp / f"numba-{key}"]


def writable(directory: Path, private: bool = False) -> bool:
    """True if ``directory`` exists or can be made, and a file can be written in it; ``private``: its
    parent must also belong to this user (a shared temp dir)."""
    try:
        directory.mkdir(parents=True, exist_ok=True, mode=0o700)
        if private and directory.parent.stat().st_uid != os.getuid():
            return False
        tempfile.TemporaryFile(dir=directory).close()
        return True
    except OSError:
        return False


def entries(directory: Path) -> list[Path]:
    """Numba's cache files under ``directory``."""
    return sorted(p for p in directory.rglob("*") if p.suffix in ENTRY_SUFFIXES and p.is_file())


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _stamp(path: Path) -> tuple[int, int, int]:
    st = path.stat()
    return st.st_ino, st.st_size, st.st_mtime_ns


def _seal_of(entry: Path) -> Path:
    return entry.with_name(entry.name + SEAL_SUFFIX)


def check_entry(entry: Path) -> bool:
    """True if ``entry`` matches its sidecar; else it and its sidecar are deleted (one line on stderr when it had
    one: corrupt, or rewritten by a process that was killed or has not sealed yet), so numba compiles it again.
    An entry this process found matching, with the same inode, size and mtime, is not read again."""
    seal_file = _seal_of(entry)
    try:
        stamp = _stamp(entry)  # before reading: a file replaced meanwhile has another stamp, so seal rehashes it
        if STATE.matched.get(entry) == stamp:
            return True
        expected = seal_file.read_text().strip() if seal_file.exists() else None
        if expected == digest(entry):
            STATE.matched[entry] = stamp
            return True
        entry.unlink(missing_ok=True)
        seal_file.unlink(missing_ok=True)
    except OSError:
        return False  # removed meanwhile (numba then finds no file) or replaced: the next read checks again
    if expected is not None:
        print(f"pso_payload: numba cache entry {entry.name} in {entry.parent} did not match its checksum (corrupt, "
              "or written by a process that was killed or is still running): dropped, to be compiled again",
              file=sys.stderr, flush=True)
    return False


def _ours(path: Path) -> bool:
    return STATE.directory is not None and path.suffix in ENTRY_SUFFIXES and path.is_relative_to(STATE.directory)


def seal_entry(entry: Path) -> None:
    """Write the sidecar of one entry as it is now (atomically: a reader sees the old sidecar or the new one)."""
    with contextlib.suppress(OSError):  # an entry another process removed meanwhile: nothing to seal
        seal_file = _seal_of(entry)
        tmp = seal_file.with_name(f"{seal_file.name}.tmp.{os.getpid()}")
        stamp = _stamp(entry)
        tmp.write_text(digest(entry) + "\n")
        os.replace(tmp, seal_file)
        STATE.matched[entry] = stamp


ORIGINALS = "_pso_payload_numba_methods"  # numba's own methods, kept on the class by the first copy loaded


def numba_methods(cls=caching.IndexDataCacheFile):
    """Numba's (_open_for_write, save, _load_index, _load_data) of ``cls``, as they were before any copy of this
    module patched them: a second copy (a module loaded twice, under two names) wraps numba's methods, not the
    first copy's wrappers (which would take the save lock twice and wait on itself)."""
    if ORIGINALS not in vars(cls):
        setattr(cls, ORIGINALS, (cls._open_for_write, cls.save, cls._load_index, cls._load_data))
    return getattr(cls, ORIGINALS)


_NUMBA_OPEN_FOR_WRITE, _NUMBA_SAVE, _NUMBA_LOAD_INDEX, _NUMBA_LOAD_DATA = numba_methods()
LOCK_SUFFIX = ".lock"


def _save_locked(self, key, data):
    """Numba's save of one signature (index read, data-file number chosen, index and data written) under an
    exclusive lock on the index's lock file: concurrent savers of one kernel take turns."""
    fd = os.open(self._index_path + LOCK_SUFFIX, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        _NUMBA_SAVE(self, key, data)
    finally:
        os.close(fd)  # releases the lock


def _check_before_read(filepath) -> None:
    path = Path(filepath)
    if _ours(path) and path.exists():
        check_entry(path)


def _load_index_checked(self):
    """Numba's read of a kernel's index (also inside ``save``), after :func:`check_entry`: a dropped index reads as
    none (numba compiles and writes a new one)."""
    _check_before_read(self._index_path)
    return _NUMBA_LOAD_INDEX(self)


def _load_data_checked(self, name):
    """Numba's read of one signature's machine code, after :func:`check_entry`: a dropped file raises
    FileNotFoundError, which numba's ``load`` takes as not cached."""
    _check_before_read(self._data_path(name))
    return _NUMBA_LOAD_DATA(self, name)


@contextlib.contextmanager
def _open_for_write_sealed(self, filepath):
    """Numba's write of a cache file (a temporary file renamed into place), then its sidecar at once, when the
    file is one of this cache's entries."""
    with _NUMBA_OPEN_FOR_WRITE(self, filepath) as f:
        yield f
    path = Path(filepath)
    if _ours(path):
        seal_entry(path)


def seal() -> None:
    """Write the sidecar of every entry written while this process ran that has none (another process's write,
    not yet sealed by it), and renew that of an entry this process found matching that has been rewritten since
    (numba rewrites an index when it adds a signature). Sealed entries this process never read are left to the
    check of the process that loads them, and unsealed ones from before it started to be dropped there: seal
    never vouches for a file nobody checked. Costs one ``stat`` per entry, no read of an unchanged one."""
    if STATE.directory is None:
        return
    for entry in entries(STATE.directory):
        seal_file = _seal_of(entry)
        with contextlib.suppress(OSError):  # an entry another process removed or replaced meanwhile
            stamp = _stamp(entry)
            seen = STATE.matched.get(entry)
            if seen == stamp or (seen is None and (seal_file.exists() or stamp[2] < STATE.started_ns)):
                continue
            d = digest(entry)
            if not seal_file.exists() or seal_file.read_text().strip() != d:
                seal_file.write_text(d + "\n")  # a torn write only makes the next check drop a good entry
            STATE.matched[entry] = stamp


def cached(kernel) -> bool:
    """True if the cache holds an index for ``kernel`` (a numba dispatcher)."""
    if STATE.directory is None:
        return False
    func = kernel.py_func
    stem = f"{Path(func.__code__.co_filename).stem}.{func.__qualname__}-"
    return any(e.name.startswith(stem) and e.suffix == ".nbi" for e in entries(STATE.directory))


@contextlib.contextmanager
def compiling(kernel):
    """Around a call of ``kernel``: one line on stderr when it has to be compiled (not yet in this
    process nor in the cache), and the cache sealed after its first call in this process."""
    first = not kernel.signatures
    if first and not cached(kernel):
        print(f"pso_payload: compiling the flight kernels once (about {COMPILE_SECONDS} s on a 2-core machine, "
              "measured; cached afterwards)", file=sys.stderr, flush=True)
    yield
    if first:
        seal()


class KernelLocator(caching._CacheLocator):
    """Numba's cache locator for every function of the kernel closure: the keyed directory."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        base = STATE.directory or candidate_dirs(STATE.key)[0]  # caching off: never written (configure)
        self._path = str(base / self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self):
        return self._path

    def get_source_stamp(self):
        return STATE.key

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not STATE.closure or Path(py_file).resolve() not in STATE.closure:
            return None
        return cls(py_func, py_file)


def _install_locator() -> None:
    caching.IndexDataCacheFile._open_for_write = _open_for_write_sealed
    caching.IndexDataCacheFile._load_index = _load_index_checked
    caching.IndexDataCacheFile._load_data = _load_data_checked
    caching.IndexDataCacheFile.save = _save_locked
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # the older numba name
    if KernelLocator not in impl._locator_classes:
        impl._locator_classes.insert(0, KernelLocator)
    chosen = getattr(numba.config, "CACHE_LOCATOR_CLASSES", "")  # newer numba: a user's list replaces ours
    if chosen and "KernelLocator" not in chosen:
        numba.config.CACHE_LOCATOR_CLASSES = f"{__name__}.KernelLocator,{chosen}"


def _disable_caching(closure) -> None:
    """Caching off: import the closure's modules now and turn off each kernel's cache."""
    top = SIM_DIR.parent.parent
    for path in closure:
        parts = list(path.relative_to(top).with_suffix("").parts)
        module = importlib.import_module(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
        for obj in vars(module).values():
            if isinstance(obj, Dispatcher):
                obj._cache.disable()


def configure() -> None:
    """Choose and check the cache directory and install the locator and the checked readers (an entry is checked
    as numba reads it). Call before any kernel of the closure is decorated."""
    closure = source_closure()
    STATE.key = cache_key(closure)
    STATE.closure = frozenset(closure)
    first, fallback = candidate_dirs(STATE.key)
    if writable(first):
        STATE.directory = first
    elif writable(fallback, private=True):
        STATE.directory = fallback
        print(f"pso_payload: numba cache directory {first} is not writable; caching the kernels in {fallback}",
              file=sys.stderr, flush=True)
    else:
        print(f"pso_payload: neither {first} nor {fallback} is writable; numba caching is off "
              "(the kernels are compiled in every process)", file=sys.stderr, flush=True)
    _install_locator()
    if STATE.directory is None:
        _disable_caching(closure)
        return
    atexit.register(seal)
