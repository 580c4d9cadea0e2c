"""report.core.output.atomic_dir: a report directory is replaced whole or not at all."""
import pytest

from pso_payload.report.core.output import atomic_dir


def test_success_replaces_the_old_report_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "old.md").write_text("old")
    with atomic_dir(out) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".tmp-rep-") and not any(tmp.iterdir())
        (tmp / "new.md").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == ["new.md"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no .tmp-/.old- leftovers


def test_failure_keeps_the_old_report_and_removes_the_temporary(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "old.md").write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_dir(out) as tmp:
            (tmp / "half.md").write_text("half")
            raise RuntimeError("figure failed")
    assert (out / "old.md").read_text() == "old" and not (out / "half.md").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_first_report_creates_missing_parents(tmp_path):
    out = tmp_path / "a" / "b" / "rep"
    with atomic_dir(out) as tmp:
        (tmp / "x").write_text("1")
    assert (out / "x").read_text() == "1"
