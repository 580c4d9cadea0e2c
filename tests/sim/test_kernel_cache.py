"""Numba's cache of the kernels can never be stale nor corrupt (sim/jit_cache.py).

The fault-injection tests run a copy of the simulator package, with two small probe kernels added to
``sim/`` (a caller and its callee in another module), in subprocesses: an unwritable cache
directory, a changed callee, a truncated entry, flipped bytes in one.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import pso_payload.sim as sim

CALLER = "from numba import njit\n\nfrom .probe_callee import value\n\n\n@njit(cache=True)\ndef run():\n    return value() + 0.5\n"
CALLEE = "from numba import njit\n\n\n@njit(cache=True)\ndef value():\n    return {}\n"
RUN = "from pso_payload.sim import probe; print(probe.run())"


def probe_tree(tmp_path: Path, callee_value: float = 1.0) -> Path:
    """A copy of pso_payload (its __init__ and sim/) under tmp_path/src, plus sim/probe.py calling sim/probe_callee.py."""
    pkg = tmp_path / "src" / "pso_payload"
    shutil.copytree(Path(sim.__file__).parent, pkg / "sim", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(Path(sim.__file__).parents[1] / "__init__.py", pkg / "__init__.py")
    (pkg / "sim" / "probe.py").write_text(CALLER)
    (pkg / "sim" / "probe_callee.py").write_text(CALLEE.format(callee_value))
    return tmp_path / "src"


def run(src: Path, code: str = RUN, **env) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "TMPDIR", "PYTHONPATH")}
    full.update(PYTHONPATH=str(src), **env)
    return subprocess.run([sys.executable, "-c", code], env=full, capture_output=True, text=True, timeout=300)


def numba_files(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if p.suffix in (".nbi", ".nbc")]


def test_a_changed_callee_is_never_stale_when_the_cache_dir_is_not_writable(tmp_path):
    src = probe_tree(tmp_path)
    (tmp_path / "a_file").write_text("")
    env = dict(NUMBA_CACHE_DIR=str(tmp_path / "a_file" / "cache"), TMPDIR=str(tmp_path / "tmp"))
    first = run(src, **env)
    assert first.returncode == 0 and first.stdout.strip() == "1.5", first.stderr
    (src / "pso_payload" / "sim" / "probe_callee.py").write_text(CALLEE.format(2.0))  # the caller's file is unchanged
    p = run(src, **env)
    assert p.returncode == 0 and p.stdout.strip() == "2.5", (p.stdout, p.stderr)  # numba alone: 1.5, stale
    assert not numba_files(src), f"numba cached next to the sources: {numba_files(src)}"
    assert numba_files(tmp_path / "tmp"), "the fallback directory holds the cache"
    lines = first.stderr.strip().splitlines()
    assert len(lines) == 1 and "is not writable; caching the kernels in" in lines[0], first.stderr


def test_no_writable_directory_turns_caching_off_and_writes_nothing(tmp_path):
    src = probe_tree(tmp_path)
    (tmp_path / "a_file").write_text("")
    p = run(src, NUMBA_CACHE_DIR=str(tmp_path / "a_file" / "cache"), TMPDIR=str(tmp_path / "a_file" / "tmp"))
    assert p.returncode == 0 and p.stdout.strip() == "1.5", p.stderr
    assert not numba_files(tmp_path), f"cache files written: {numba_files(tmp_path)}"
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "numba caching is off" in lines[0], p.stderr


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def flip_elf_header(path: Path) -> None:
    """Invert 32 bytes of the object code's ELF header (numba alone: 'LLVM ERROR: section header table goes
    past the end of the file', SIGABRT)."""
    b = bytearray(path.read_bytes())
    i = b.find(b"\x7fELF")
    assert i >= 0
    for k in range(i + 16, i + 48):
        b[k] ^= 0xFF
    path.write_bytes(b)


@pytest.mark.parametrize("suffix, damage", [(".nbi", truncate), (".nbc", truncate), (".nbc", flip_elf_header)],
                         ids=["truncated-index", "truncated-data", "flipped-bytes"])
def test_a_corrupt_entry_is_dropped_and_rebuilt_with_one_line(tmp_path, suffix, damage):
    src = probe_tree(tmp_path)
    cache = tmp_path / "cache"
    p = run(src, NUMBA_CACHE_DIR=str(cache))
    assert p.returncode == 0 and p.stdout.strip() == "1.5" and not p.stderr, p.stderr
    entry, = [e for e in numba_files(cache) if e.name.startswith("probe.run-") and e.suffix == suffix]
    damage(entry)
    p = run(src, NUMBA_CACHE_DIR=str(cache))  # numba alone: UnpicklingError, or an LLVM abort (exit 134)
    assert p.returncode == 0 and p.stdout.strip() == "1.5", (p.returncode, p.stderr[-500:])
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "did not match its checksum" in lines[0] and entry.name in lines[0], p.stderr
    p = run(src, NUMBA_CACHE_DIR=str(cache))  # rebuilt and sealed: nothing to say
    assert p.returncode == 0 and p.stdout.strip() == "1.5" and not p.stderr, p.stderr


TWICE = "from numba import njit\n\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n"
COMPILE_AND_WAIT = """import sys
from pso_payload.sim import jit_cache, probe_twice
with jit_cache.compiling(probe_twice.twice):  # the first call, sealed after it (as fly_batch's in closed_loop)
    probe_twice.twice(1)
probe_twice.twice(1.0)  # a second signature: numba rewrites the index, this process lives on
print("compiled", flush=True)
sys.stdin.readline()
"""
LATER = "from pso_payload.sim import probe_twice\nprint(probe_twice.twice(2.0), sum(probe_twice.twice.stats.cache_hits.values()))"


def test_a_signature_compiled_by_a_live_process_is_kept_by_a_process_started_meanwhile(tmp_path):
    """A process that adds a signature (a test flying another vehicle) rewrites the index; sealed only at its exit,
    every process started meanwhile dropped the index (one line) and compiled every kernel again."""
    src = probe_tree(tmp_path)
    (src / "pso_payload" / "sim" / "probe_twice.py").write_text(TWICE)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "TMPDIR", "PYTHONPATH")}
    env.update(PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    first = subprocess.Popen([sys.executable, "-c", COMPILE_AND_WAIT], env=env, stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert first.stdout.readline().strip() == "compiled", first.stderr.read()
        p = run(src, LATER, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
        assert p.returncode == 0 and not p.stderr, p.stderr  # nothing dropped
        assert p.stdout.split() == ["4.0", "1"], p.stdout  # twice(float64) loaded from the cache, not compiled
    finally:
        first.communicate("\n", timeout=60)


def test_a_cold_cache_is_announced_once(tmp_path):
    src = probe_tree(tmp_path)
    code = "from pso_payload.sim import jit_cache, probe\nwith jit_cache.compiling(probe.run):\n    print(probe.run())"
    first = run(src, code, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    second = run(src, code, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    assert first.stdout.strip() == second.stdout.strip() == "1.5", first.stderr + second.stderr
    assert first.stderr.startswith("pso_payload: compiling the flight kernels once (about ") and \
        len(first.stderr.splitlines()) == 1, first.stderr
    assert not second.stderr, second.stderr


def test_the_key_covers_every_module_of_the_closure_and_the_toolchain(tmp_path, monkeypatch):
    from pso_payload.sim import jit_cache

    files = []
    for name, text in (("a.py", "x = 1\n"), ("b.py", "def f():\n    return 1\n")):
        (tmp_path / name).write_text(text)
        files.append(tmp_path / name)
    k0 = jit_cache.cache_key(files, tmp_path)
    (tmp_path / "b.py").write_text("def f():\n    return 2\n")  # a callee changes, its caller does not
    k1 = jit_cache.cache_key(files, tmp_path)
    (tmp_path / "b.py").rename(tmp_path / "c.py")  # a renamed module changes the key too
    k2 = jit_cache.cache_key([tmp_path / "a.py", tmp_path / "c.py"], tmp_path)
    monkeypatch.setattr(jit_cache.numpy, "__version__", "0.0")  # so does another numpy (numba, llvmlite, CPU)
    k3 = jit_cache.cache_key([tmp_path / "a.py", tmp_path / "c.py"], tmp_path)
    assert len({k0, k1, k2, k3}) == 4 and all(len(k) == 16 for k in (k0, k1, k2, k3))


def test_the_closure_follows_imports_out_of_sim(tmp_path):
    from pso_payload.sim import jit_cache

    pkg = tmp_path / "pkg"
    (pkg / "sim").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "util.py").write_text("from . import helpers\n")
    (pkg / "helpers.py").write_text("")
    (pkg / "unused.py").write_text("")
    (pkg / "sim" / "__init__.py").write_text("")
    (pkg / "sim" / "k.py").write_text("import math\n\n\ndef f():\n    from ..util import g\n")
    got = {p.relative_to(tmp_path).as_posix() for p in jit_cache.source_closure(pkg / "sim")}
    assert got == {"pkg/__init__.py", "pkg/sim/__init__.py", "pkg/sim/k.py", "pkg/util.py", "pkg/helpers.py"}
    real = {p.name for p in jit_cache.source_closure()}
    assert {"kernel.py", "steps.py", "plant.py", "control.py", "jit_cache.py"} <= real


def test_the_kernels_use_the_keyed_directory(monkeypatch, tmp_path):
    from pso_payload.sim import jit_cache, kernel

    assert jit_cache.STATE.directory in jit_cache.candidate_dirs(jit_cache.cache_key())
    assert jit_cache.STATE.directory.name == f"numba-{jit_cache.STATE.key}"
    assert kernel.fly_batch._cache.cache_path.startswith(str(jit_cache.STATE.directory))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("TMPDIR", str(tmp_path / "t"))
    assert jit_cache.candidate_dirs("abc") == [tmp_path / "numba-abc", tmp_path / "t" / f"pso_payload-{os.getuid()}" / "numba-abc"]


def test_two_savers_adding_signatures_at_once_each_keep_their_own_machine_code(tmp_path, monkeypatch):
    """Numba adds a signature by reading the index, choosing a free data-file number and writing both, unlocked: a
    second process adding another signature in between chose the same number, and one index pointed at the other's
    code. Forced here with two savers of one entry: the first pauses between reading and writing the index until the
    second has saved (at most 1 s); under jit_cache's lock the second waits instead, and each key loads its own data."""
    import threading

    from numba.core import caching

    from pso_payload.sim import jit_cache

    assert caching.IndexDataCacheFile.save is jit_cache._save_locked
    first, second = (caching.IndexDataCacheFile(str(tmp_path), "kernel.fly_batch-1.py311", "stamp") for _ in range(2))
    paused, second_saved = threading.Event(), threading.Event()
    write_index = caching.IndexDataCacheFile._save_index

    def pausing(self, overloads):
        if self is first:
            paused.set()
            second_saved.wait(timeout=1.0)
        write_index(self, overloads)

    monkeypatch.setattr(caching.IndexDataCacheFile, "_save_index", pausing)
    a = threading.Thread(target=first.save, args=("signature A", "machine code A"))
    a.start()
    assert paused.wait(timeout=10)

    def save_second():
        second.save("signature B", "machine code B")
        second_saved.set()

    b = threading.Thread(target=save_second)
    b.start()
    a.join(timeout=30)
    b.join(timeout=30)
    reader = caching.IndexDataCacheFile(str(tmp_path), "kernel.fly_batch-1.py311", "stamp")
    assert reader.load("signature A") == "machine code A"
    assert reader.load("signature B") == "machine code B"


def test_seal_reads_only_the_entries_changed_since_this_process_checked_them(tmp_path, monkeypatch):
    """seal runs after each kernel's first call and at exit; it reads an entry only when it was written while this
    process ran and has no sidecar, or this process found it matching and it has been replaced since (numba
    replaces a file to change it); check_entry (before numba reads an entry) reads it once per process."""
    import hashlib

    from pso_payload.sim import jit_cache

    d = tmp_path / "numba-k"
    d.mkdir()
    index, data, old = d / "mod.f-1.py311.nbi", d / "mod.f-1.py311.1.nbc", d / "mod.g-9.py311.nbi"
    old.write_bytes(b"left unsealed by a process that was killed")
    os.utime(old, ns=(1, 1))
    sidecar = lambda e: e.with_name(e.name + jit_cache.SEAL_SUFFIX)
    read: list[str] = []
    real = jit_cache.digest
    monkeypatch.setattr(jit_cache, "digest", lambda p: (read.append(p.name), real(p))[1])
    monkeypatch.setattr(jit_cache, "STATE", jit_cache.CacheState(key="k", directory=d))
    index.write_bytes(b"index")
    data.write_bytes(b"data")  # written while this process runs, not sealed yet (another process)
    jit_cache.seal()
    assert sorted(read) == sorted([index.name, data.name]) and not sidecar(old).exists()  # old: nobody checked it
    assert sidecar(data).read_text().strip() == hashlib.sha256(b"data").hexdigest()
    read.clear()
    jit_cache.seal()
    assert read == []  # nothing changed: nothing read
    tmp = d / "new.tmp"
    tmp.write_bytes(b"data, second signature")
    os.replace(tmp, data)  # as numba rewrites an entry
    jit_cache.seal()
    assert read == [data.name]
    assert sidecar(data).read_text().strip() == hashlib.sha256(b"data, second signature").hexdigest()
    monkeypatch.setattr(jit_cache, "STATE", jit_cache.CacheState(key="k", directory=d))  # another process
    read.clear()
    jit_cache.seal()
    assert read == []  # sealed entries it never read are not read: they are checked where they are loaded
    assert jit_cache.check_entry(data) and jit_cache.check_entry(data) and read == [data.name]  # once per process
    assert not jit_cache.check_entry(old) and not old.exists()  # unsealed from before: dropped when read
    read.clear()
    jit_cache.seal()
    assert read == []


def test_a_process_reads_only_the_cache_entries_it_loads(tmp_path):
    """Checking is per entry, as numba reads it: a damaged entry of a kernel the process never calls is neither read
    nor dropped (it is checked by the process that loads it)."""
    src = probe_tree(tmp_path)
    (src / "pso_payload" / "sim" / "probe_twice.py").write_text(TWICE)
    cache = tmp_path / "cache"
    both = "from pso_payload.sim import probe, probe_twice\nprint(probe.run(), probe_twice.twice(2.0))"
    p = run(src, both, NUMBA_CACHE_DIR=str(cache))
    assert p.returncode == 0 and p.stdout.split() == ["1.5", "4.0"] and not p.stderr, p.stderr
    other, = [e for e in numba_files(cache) if e.name.startswith("probe_twice.twice-") and e.suffix == ".nbc"]
    truncate(other)
    p = run(src, NUMBA_CACHE_DIR=str(cache))  # probe.run only
    assert p.returncode == 0 and p.stdout.strip() == "1.5" and not p.stderr, p.stderr
    assert other.exists()  # not read, not dropped
    p = run(src, both, NUMBA_CACHE_DIR=str(cache))
    assert p.returncode == 0 and p.stdout.split() == ["1.5", "4.0"], p.stderr
    assert "did not match its checksum" in p.stderr and other.name in p.stderr


def test_a_second_copy_of_the_cache_module_wraps_numbas_methods_not_the_first_copys(tmp_path):
    """A module loaded twice (here under another name) used to wrap the first copy's wrappers: its save took the
    lock file twice through two descriptors and waited on itself for ever."""
    import importlib.util

    from numba.core import caching

    from pso_payload.sim import jit_cache

    spec = importlib.util.spec_from_file_location("jit_cache_copy", jit_cache.__file__)
    copy = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = copy  # its dataclasses look their module up
    try:
        spec.loader.exec_module(copy)
    finally:
        del sys.modules[spec.name]
    assert caching.IndexDataCacheFile.save is jit_cache._save_locked  # the first copy's patch is in place
    for name in ("_NUMBA_SAVE", "_NUMBA_OPEN_FOR_WRITE", "_NUMBA_LOAD_INDEX", "_NUMBA_LOAD_DATA"):
        assert getattr(copy, name) is getattr(jit_cache, name), name  # numba's own, not the first copy's wrapper
    assert copy._NUMBA_SAVE not in (jit_cache._save_locked, copy._save_locked)
