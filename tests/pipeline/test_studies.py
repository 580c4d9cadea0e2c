"""Studies as configs (issue 22 item 3): conf/study/*.yaml planned by pipeline/study/, the commands they run,
reuse by config hash, the generalise study end to end (the reference study's best known J: tests/report/test_study_reports.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pso_payload.pipeline import evaluate as ev
from pso_payload.pipeline import jobdir
from pso_payload.pipeline.study import cli, cost, execute, spec


def study(*args: str, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pso_payload.study", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "PYTHONWARNINGS": "ignore"})


def jobs_of(s: spec.Study) -> list[tuple[str, dict]]:
    return [(sw.name, j) for sw in s.sweeps for j in sw.jobs()]


# --------------------------------------------------------------------------- planning


@pytest.mark.parametrize("name, jobs, flights", [
    ("quick", 8, 144), ("paper", 300, 1_500_000), ("budget", 400, 4_240_000), ("generalise", 40, 900_000),
    ("reference", 8, 800_000), ("leader_limits", 14, 28_000)])
def test_every_study_plans_the_jobs_of_its_former_script(name, jobs, flights, tmp_path):
    s = spec.load(name, root=tmp_path)
    text, _ = cost.lines(s, list(s.sweeps))
    assert f"{name} study: {jobs} jobs, {flights:,} closed-loop flights in the optimisers" in text[-1]
    assert all(sw.dir.is_absolute() and str(sw.dir).startswith(str(tmp_path)) for sw in s.sweeps)


def test_the_budget_split_and_the_ngopt_filter():
    pytest.importorskip("nevergrad")
    from pso_payload.optim.ngopt import metamodel_works

    s = spec.load("budget", [("variants", ["classic", "tviw", "ngopt"]), ("layouts", ["paper", "dense"])])
    by = {sw.name: sw for sw in s.sweeps}
    assert dict(by["prefix"].axes)["variant"] == ("classic",) and dict(by["prefix"].axes)["budget.iterations"] == ("400",)
    assert dict(by["budgets"].axes)["budget.iterations"] == ("10", "20", "40", "100", "200", "400")
    ngopt = [int(k) for k in dict(by["ngopt"].axes)["budget.iterations"]]
    assert ngopt == ([10, 20, 40, 100, 200, 400] if metamodel_works() else [100, 200, 400])
    assert [sw.dir.name for sw in s.sweeps] == ["prefix", "budgets", "ngopt"]
    _, total = cost.lines(s, list(s.sweeps))
    tuning = 20 * (20000 + 38500 + 50 * sum(ngopt))  # classic 20,000 + TVIW 38,500 + NGOpt per layout and seed
    assert any(f"{tuning:,} closed-loop flights" in line for line in cost.lines(s, list(s.sweeps))[0])
    assert total > tuning


def test_regroup_covers_exactly_the_jobs_with_few_products():
    keys = ["variant", "layout", "seed"]
    jobs = [dict(zip(keys, (v, lay, str(s)))) for v in ("classic", "de") for lay in ("paper", "static") for s in range(3)]
    jobs = [j for j in jobs if not (j["variant"] == "de" and j["layout"] == "static" and j["seed"] == "1")]
    sweeps = spec.regroup("x", Path("/d"), (), keys, jobs)
    assert sorted(tuple(j.values()) for sw in sweeps for j in sw.jobs()) == sorted(tuple(j.values()) for j in jobs)
    assert len(sweeps) == 3  # classic: one product; de: paper x 0-2, static x {0, 2}
    assert spec.regroup("x", Path("/d"), (), keys, []) == []


@pytest.mark.parametrize("settings, message", [
    (["sedes=2"], "unknown study key 'sedes'"),
    (["budgets=7,24", "particles=6"], "budget.evaluations must be multiples of budget.particles = 6"),
    (["variants=classic,pso"], "variant must be one of"),
    (["experiment=nope"], "experiment/nope"),
    (["layouts=paper,sparce"], "layout must be one of dense, paper, sparse, static (conf/layout/), got 'sparce'"),
])
def test_a_bad_study_setting_exits_2_naming_it_and_writes_nothing(settings, message, tmp_path):
    p = study("budget", *(a for s in settings for a in ("--set", s)), "--set", f"sweep_dir={tmp_path / 'm'}",
              cwd=tmp_path, timeout=120)
    assert p.returncode == 2 and message in p.stderr and "nothing was run" in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_generalise_study_flies_the_leader_it_is_given(tmp_path):
    """``planner`` (pipelines/generalise.py --planner): absent by default (the experiment's leader: the jobs and their
    directories as before), else every job flies it; an unknown one is refused before anything runs."""
    default = jobs_of(spec.load("generalise", root=tmp_path))
    assert len(default) == 40 and not any("planner" in j for _, j in default)
    given = jobs_of(spec.load("generalise", [("planner", "all")], tmp_path))
    assert len(given) == 40 and {j["planner"] for _, j in given} == {"all"}
    assert [{k: v for k, v in j.items() if k != "planner"} for _, j in given] == [j for _, j in default]
    with pytest.raises(spec.StudyError, match=r"sweep generalise: planner must be one of all, .*got 'alll'"):
        spec.load("generalise", [("planner", "alll")], tmp_path)


def test_a_bad_value_in_a_later_sweep_stops_the_study_before_its_first_job(tmp_path):
    p = study("paper", "--set", "layouts=paper,nolayout", "--set", "seeds=1", "--set", "other_seeds=1",
              "--set", "variants=classic", "--set", f"sweep_dir={tmp_path / 'm'}", cwd=tmp_path, timeout=300)
    assert p.returncode == 2 and "sweep others" in p.stderr and "nolayout" in p.stderr, p.stderr
    assert "pso_payload.run" not in p.stdout and list(tmp_path.iterdir()) == []


def test_set_values_a_list_and_show(tmp_path):
    cfg = spec.load_config("paper", ["layouts=paper,dense", "seeds=3"])
    assert list(cfg.layouts) == ["paper", "dense"] and cfg.seeds == 3
    s = spec.load("paper", ["layouts=paper,dense", "seeds=3", "other_seeds=0"], tmp_path)
    assert [sw.name for sw in s.sweeps] == ["paper"] and s.sweeps[0].size() == 18  # no seed on dense: no sweep
    p = study("quick", "--show", "--set", "seeds=5", cwd=tmp_path, timeout=60)
    assert p.returncode == 0 and "seeds: 5" in p.stdout


# --------------------------------------------------------------------------- the commands


def test_the_paper_study_passes_the_launcher_and_overrides_through(monkeypatch, tmp_path):
    calls = []
    monkeypatch.setattr(execute, "stage", lambda cmd, cwd: calls.append([str(c) for c in cmd]) or 0)
    code = cli.script("paper", tmp_path, [("seeds", 2), ("layouts", ["paper", "dense"]), ("launcher", "ray_cluster"),
                                           ("overrides", ["hydra.launcher.ray.remote.num_cpus=2"]),
                                           ("sweep_dir", "multirun/x")], "test")
    assert code == 2  # the sweeps were not run (stage is mocked): no sweep directory for the report
    sweeps = [c for c in calls if "pso_payload.run" in c]
    assert len(sweeps) == 2
    for c in sweeps:
        assert "hydra/launcher=ray_cluster" in c and "hydra.launcher.ray.remote.num_cpus=2" in c
        assert not any(a.startswith("hydra.launcher.n_jobs") for a in c)  # joblib-only
        (sweep_dir,) = [a.split("=", 1)[1] for a in c if a.startswith("hydra.sweep.dir=")]
        assert Path(sweep_dir).is_absolute() and sweep_dir.startswith(str(tmp_path / "multirun" / "x"))


def test_the_report_command_fills_inputs_and_leaves_out_null_options(tmp_path):
    s = spec.load("budget", [("best_known", None), ("budgets", [500, 1000])], tmp_path)
    values = {"inputs": [tmp_path / "a", tmp_path / "b"], "sweeps": {}, "command": "c", "sweep_minutes": None}
    cmd = execute.report_command(s, values)
    assert cmd[1:5] == ["-m", "pso_payload.report.budget", str(tmp_path / "a"), str(tmp_path / "b")]
    assert cmd[cmd.index("--budgets") + 1] == "500,1000" and "--best-known" not in cmd
    ref = spec.load("reference", [("also", ["x", "y"])], tmp_path)
    cmd = execute.report_command(ref, {**values, "sweep_minutes": 2.5})
    assert cmd[1:5] == ["-m", "pso_payload.report.reference", str(tmp_path / "a"), str(tmp_path / "b")]
    assert cmd[-4:] == ["--also", "x", "--also", "y"] and cmd[cmd.index("--minutes") + 1] == "2.5"
    lim = spec.load("leader_limits", [("seeds", 0)], tmp_path)  # no job planned: no {sweep:...} directory
    assert execute.report_command(lim, {**values, "sweeps": {}})[2:4] == ["pso_payload.report.leader_limits", "--out"]


# --------------------------------------------------------------------------- the generalise study end to end


def test_the_generalise_study_end_to_end_at_a_tiny_budget(tmp_path):
    sweep, out = tmp_path / "sweep", tmp_path / "report"
    args = ["generalise", *(a for kv in (("experiment", "quick"), ("train", "1,2"), ("scenarios", 4),
                                          ("variants", "classic"), ("seeds", 1), ("sweep_dir", sweep), ("out", out))
                            for a in ("--set", f"{kv[0]}={kv[1]}"))]
    dry = study(*args, "--dry-run", cwd=tmp_path, timeout=120)
    assert dry.returncode == 0, dry.stderr
    assert "  2 jobs x 18 evaluations x 2 scenario(s) = 72 flights" in dry.stdout and not sweep.exists()
    assert "held-out evaluation: 4 jobs x 4 scenarios x 3 gain vectors = 48 flights" in dry.stdout
    p = study(*args, cwd=tmp_path, timeout=900)  # a loaded machine: the former script test took ~300 s under load
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    jobs = sorted(d.parent for d in sweep.rglob(jobdir.SUMMARY))
    assert len(jobs) == 4 and all((d / ev.EVALUATION).is_file() for d in jobs)
    recorded = [d for d in jobs if (d / ev.HELDOUT_RECORDING).is_file()]
    assert sorted(json.loads((d / jobdir.SUMMARY).read_text())["layout"] for d in recorded) == ["paper", "static"]
    assert all("scenario.train=2" in d.name for d in recorded)  # one per family: the larger K
    for d in jobs:  # both modes: family draws with robust.yaml's noise; only K differs
        e = json.loads((d / ev.EVALUATION_SUMMARY).read_text())
        assert e["held_out"] == 4 and e["scenario"]["distribution"] == "family" and e["scenario"]["swing_noise"] == 0.1
    table = pd.read_csv(out / "generalisation.csv")
    for d in jobs:
        s = json.loads((d / jobdir.SUMMARY).read_text())
        t = pd.read_parquet(d / ev.EVALUATION)
        t = t[t.gains == "tuned"]
        row = table[(table.layout == s["layout"]) & (table.K == s["train_scenarios"])].iloc[0]
        assert row.collisions == int((t.status == "collision").sum()) and row.J_median == float(np.median(t.J))
    comp = pd.read_csv(out / "comparisons.csv")  # per-seed tests: 1 seed per mode here
    assert set(comp.layout) == {"paper", "static"} and set(comp.seeds) == {1}
    assert set(pd.read_csv(out / "pooled.csv").pairs) == {4}  # the scenario-level description
    text = (out / "README.md").read_text()
    assert "4 jobs used, 0 not used" in text and "## Provenance" in text and "differ only in K" in text


def test_the_quick_pipeline_writes_a_scratch_report_unless_told_to_update(tmp_path):
    """pipelines/quick.py leaves the committed reports/quick alone by default (issue 23.6); --dry-run shows where."""
    script = Path(__file__).resolve().parents[2] / "pipelines" / "quick.py"
    run = lambda *a: subprocess.run([sys.executable, str(script), "--dry-run", *a], cwd=tmp_path, capture_output=True,
                                    text=True, timeout=120, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    scratch, update, own = run(), run("--update"), run("--out", "elsewhere")
    assert scratch.returncode == update.returncode == own.returncode == 0, scratch.stderr
    assert scratch.stdout.splitlines()[-1].endswith("--out multirun/quick/report")
    assert update.stdout.splitlines()[-1].endswith("--out reports/quick")
    assert own.stdout.splitlines()[-1].endswith("--out elsewhere")
    assert not (tmp_path / "reports").exists() and not (tmp_path / "multirun").exists()  # a dry run writes nothing


def _has(module: str) -> bool:
    import importlib.util
    return importlib.util.find_spec(module) is not None


@pytest.mark.parametrize("name, jobs", [("quick", 8), ("paper", 300), ("budget", 400 if _has("nevergrad") else 380), ("generalise", 40),
                                        ("reference", 8), ("leader_limits", 14), ("planners", 36)])
def test_every_pipeline_script_dry_runs_its_study(name, jobs, tmp_path, monkeypatch, capsys):
    """Each pipelines/NAME.py takes --dry-run: it prints the plan and its cost (the study's own numbers), runs and
    writes nothing."""
    import importlib.util
    path = Path(__file__).resolve().parents[2] / "pipelines" / f"{name}.py"
    module_spec = importlib.util.spec_from_file_location(f"_pipeline_{name}", path)
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(execute.subprocess, "run", lambda *a, **k: pytest.fail(f"a dry run ran {a}"), raising=False)
    assert module.main(["--dry-run"]) == 0
    out = capsys.readouterr().out
    assert f"{name} study: {jobs} jobs" in out and out.splitlines()[-1].startswith("report: ")
    assert not list(tmp_path.iterdir())


def test_a_sweep_smaller_than_the_pool_gets_one_worker_per_job(tmp_path):
    """joblib gives each worker cores // n_jobs numba threads: a one-job sweep must not hold a second, idle worker."""
    one = spec.load("reference", [("layouts", ["paper"]), ("workers", 2)], tmp_path)
    four = spec.load("reference", [("workers", 2)], tmp_path)
    for s, n in ((one, 1), (four, 2)):
        for sw in s.sweeps:
            pools = [a for a in execute.sweep_command(s, sw) if a.startswith("hydra.launcher.n_jobs=")]
            assert pools == [f"hydra.launcher.n_jobs={n}"], (sw.name, pools)
    three = spec.load("reference", [("layouts", ["paper", "dense", "static"]), ("workers", 8)], tmp_path)
    assert "hydra.launcher.n_jobs=3" in execute.sweep_command(three, three.sweeps[0])
