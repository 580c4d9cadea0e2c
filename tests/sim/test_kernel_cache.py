"""Numba's cache is keyed on the whole simulator's source (sim/__init__.py): a changed callee is never stale."""

import numba

import pso_payload.sim as sim


def test_the_cache_directory_is_keyed_on_every_module(tmp_path):
    files = []
    for name, text in (("a.py", "x = 1\n"), ("b.py", "def f():\n    return 1\n")):
        (tmp_path / name).write_text(text)
        files.append(tmp_path / name)
    d0 = sim.source_digest(files)
    (tmp_path / "b.py").write_text("def f():\n    return 2\n")  # a callee changes, its caller does not
    d1 = sim.source_digest(files)
    (tmp_path / "b.py").rename(tmp_path / "c.py")  # a renamed module changes the key too
    d2 = sim.source_digest([tmp_path / "a.py", tmp_path / "c.py"])
    assert len({d0, d1, d2}) == 3 and all(len(d) == 16 for d in (d0, d1, d2))
    assert sim.source_digest(files[:1]) == sim.source_digest(files[:1])


def test_numba_uses_the_keyed_directory(monkeypatch, tmp_path):
    assert numba.config.CACHE_DIR == str(sim.kernel_cache_dir())
    assert sim.kernel_cache_dir().name == f"numba-{sim.source_digest()}"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert sim.kernel_cache_dir("abc") == tmp_path / "numba-abc"
