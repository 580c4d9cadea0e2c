"""benchmarks/sweep_tails.py: each sweep's span and idle tail read off a study's output."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "sweep_tails.py"
LOG = """=== 2026-12-18T13:43:12Z start python -m pso_payload.study reference
[2026-12-18 13:43:19,044][HYDRA] Joblib.Parallel(n_jobs=2,backend=loky) is launching 3 jobs
[2026-12-18 13:45:19,100][pso_payload.pipeline.job][INFO] - done: de seed=0 layout=paper: J=1
[2026-12-18 13:46:19,100][pso_payload.pipeline.job][INFO] - done: de seed=0 layout=sparse: J=1
[2026-12-18 13:49:19,100][pso_payload.pipeline.job][INFO] - done: de seed=0 layout=dense: J=1
[2026-12-18 13:50:00,000][HYDRA] Joblib.Parallel(n_jobs=2,backend=loky) is launching 4 jobs
[2026-12-18 13:51:00,000][pso_payload.pipeline.job][INFO] - done: cmaes seed=0 layout=paper: J=1
"""


def _module():
    spec = importlib.util.spec_from_file_location("sweep_tails", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_each_sweep_gets_its_span_and_tail(tmp_path, capsys):
    log = tmp_path / "study.log"
    log.write_text(LOG)
    assert _module().main([str(log)]) == 0
    rows = capsys.readouterr().out.splitlines()[2:]
    assert rows == ["| 1 | 3 | 3 | 6.0 | 3.0 |", "| 2 | 4 | 1 | 1.0 | nan |"]


def test_a_log_without_a_sweep_is_an_error(tmp_path, capsys):
    log = tmp_path / "empty.log"
    log.write_text("nothing here\n")
    assert _module().main([str(log)]) == 1
    assert "no sweep" in capsys.readouterr().err
