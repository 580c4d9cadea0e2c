"""Which code produced a job: the checkout's commit, or the one recorded when a non-editable copy was built."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pso_payload.pipeline import job as J
from pso_payload.pipeline import provenance as P

ROOT = Path(__file__).resolve().parents[2]
GIT = ["git", "-c", "user.name=test", "-c", "user.email=test@example.com", "-c", "commit.gpgsign=false"]


def test_a_checkout_reports_its_head():
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    assert P.checkout_commit(ROOT).split("-")[0] == head.stdout.strip()
    assert J.git_commit() == P.source_commit()


def test_build_commit_reads_the_recorded_file(tmp_path):
    assert P.build_commit(tmp_path) is None
    (tmp_path / P.BUILD_COMMIT).write_text("abc123\n")
    assert P.build_commit(tmp_path) == "abc123"


def test_a_built_copy_remembers_the_commit_it_was_built_from(tmp_path):
    """setup.py's build_py writes BUILD_COMMIT; the installed copy (no git around it) reports that commit."""
    repo = tmp_path / "repo"
    shutil.copytree(ROOT / "src", repo / "src", symlinks=True,
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", P.BUILD_COMMIT))
    shutil.copytree(ROOT / "conf", repo / "conf")
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy(ROOT / name, repo / name)
    for cmd in (["init", "-q"], ["add", "-A"], ["commit", "-q", "-m", "x"]):
        subprocess.run([*GIT, "-C", str(repo), *cmd], check=True, capture_output=True)
    sha = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()

    def build(lib: Path) -> str:
        p = subprocess.run([sys.executable, "setup.py", "-q", "build_py", "--build-lib", str(lib)], cwd=repo,
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr[-2000:]
        return (lib / "pso_payload" / P.BUILD_COMMIT).read_text().strip()

    assert build(tmp_path / "lib") == sha
    assert not (repo / "src" / "pso_payload" / P.BUILD_COMMIT).exists()  # never written into the source tree
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    p = subprocess.run([sys.executable, "-c", "from pso_payload.pipeline import job; print(job.git_commit())"],
                       cwd=elsewhere, env={**os.environ, "PYTHONPATH": str(tmp_path / "lib")}, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == sha
    (repo / "conf" / "config.yaml").write_text((repo / "conf" / "config.yaml").read_text() + "\n# edited\n")
    assert build(tmp_path / "lib2") == sha + "-dirty"
