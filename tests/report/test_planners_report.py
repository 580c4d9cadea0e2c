"""End to end at a tiny size: the planners study (2 planners, 1 family, 6 x 3 budget, K = 8, 5 held-out
scenarios) runs its sweep, the held-out evaluation and the report; the report opens with Findings and has the
table, the paired test and both figures."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_tiny_planners_study_end_to_end(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    sets = ["planners=paper,all", "layouts=paper", "seeds=1", "particles=6", "iterations=3", "scenarios=5",
            "workers=1", f"sweep_dir={tmp_path / 'multirun'}", f"out={tmp_path / 'report'}"]
    cmd = [sys.executable, "-m", "pso_payload.study", "planners", *sum((["--set", s] for s in sets), [])]
    p = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    out = tmp_path / "report"
    text = (out / "README.md").read_text()
    assert text.split("\n## ")[1].startswith("Findings")
    assert "On held-out `paper` fields paper delivers" in text and "The best planner on `paper` is" in text
    assert "McNemar" in text and "## Provenance" in text and "jobs from commit(s): `" in text
    # the evaluation re-flies every tuned flight at 1 ms and with the plant alone; the report splits the changes
    assert "Of the 10 held-out flights flown again at dt = 1 ms" in " ".join(text.split())
    assert "with only the plant at 1 ms (the controllers at the jobs' dt)" in " ".join(text.split())
    assert "held-out evaluations flown by commit(s): `" in text and "`not recorded`" not in text
    for name in ("planners.md", "planners.csv", "planners.tex", "fields.png", "tradeoff.png", "not_used.csv"):
        assert (out / name).is_file(), name
    import pandas as pd

    rows = pd.read_csv(out / "planners.csv")
    assert list(rows.planner) == ["paper", "all"] and set(rows.n) == {5}
    assert rows.loc[rows.planner == "all", "pairs"].item() == 5
