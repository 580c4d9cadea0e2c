"""The command line as a user meets it: ``--help`` (what, groups, keys with units, examples) and config errors
import nothing heavy; every config error is found before anything runs (exit 2, stderr, nothing written); the
sweep is expanded like Hydra's basic sweeper; the end-of-run summary (basic and joblib launchers) names every
job, its status, the failures and the next commands; a sweep with a failed job exits 1 naming it."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import run as R
from pso_payload.pipeline import schema as S
from pso_payload.pipeline import console as sm
from pso_payload.pipeline.jobdir import RECORDING, read_summary
from pso_payload.sim.gains import GAIN_NAMES
from pso_payload.sim.statuses import STATUS

QUICK = ["experiment=quick", "job.progress=false", "job.record=false"]
# must not be imported by --help or a config error (scipy.optimize comes with optim.de, see the README)
HEAVY = ("scipy.signal", "pso_payload.sim.kernel", "pso_payload.sim.closed_loop", "pso_payload.pipeline.job",
         "pso_payload.pipeline.recording", "pso_payload.pipeline.jobfiles", "rerun", "pandas", "pyarrow", "matplotlib")


def cli(args, cwd, timeout=300, importtime=False):
    flags = ["-X", "importtime"] if importtime else []
    return subprocess.run([sys.executable, *flags, "-m", "pso_payload.run", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def imported(stderr: str) -> set[str]:
    """Module names from ``python -X importtime`` output."""
    return {m.group(1) for m in re.finditer(r"^import time:\s+\d+ \|\s+\d+ \|\s*(\S+)$", stderr, re.M)}


def written(cwd: Path) -> list[str]:
    return sorted(p.name for p in cwd.iterdir())


# --------------------------------------------------------------------------- --help


def test_help_says_what_it_does_with_keys_units_and_examples(tmp_path):
    p = cli(["--help"], tmp_path, importtime=True)
    assert p.returncode == 0, p.stderr[-2000:]
    out = p.stdout
    assert "Tunes the six virtual-leader gains" in out and "J = int t |e| dt" in out
    variants = ", ".join(sorted(p.stem for p in (C.CONF_DIR / "variant").glob("*.yaml")))
    for group in (f"variant: {variants}", "layout: dense, paper, sparse, static", "cost: delivery, safe, time",
                  "scenario: robust, single", "hydra/launcher"):
        assert group in out
    for unit in ("sim.dt                      integration step [s]", "vehicle.m_q                 quadrotor mass [kg]",
                 "[m/s]"):
        assert unit in out
    examples = re.findall(r"^\s+(python -m pso_payload\.run .*?)\s+#", out, re.M)
    assert len(examples) == 3
    keys = set(re.findall(r"\b((?:sim|budget|variant|layout|vehicle|planner|job|cost|scenario)\.[a-z_]+)\b", out))
    assert len(keys) > 20
    for key in keys:  # the help cannot drift from the schema
        S.check_key(key)
    for ex in examples:  # nor can its examples
        args = R.parse_args(ex.split()[3:])
        C.check_overrides(list(args.overrides))
    assert "Powered by Hydra" not in out
    by_hydra = subprocess.run([sys.executable, "-c", "import sys; sys.argv = ['run', '--help']; "
                               "from pso_payload.pipeline import run; run.hydra_main()"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)
    assert by_hydra.returncode == 0 and by_hydra.stdout == out  # the fast rendering is Hydra's, verbatim
    assert not set(HEAVY) & imported(p.stderr), set(HEAVY) & imported(p.stderr)
    assert written(tmp_path) == []


def test_help_is_what_the_template_file_holds():
    text = (C.CONF_DIR / "hydra" / "help" / "pso_payload.yaml").read_text()
    assert "python -m pso_payload.view" in text and "$APP_CONFIG_GROUPS" in text


# --------------------------------------------------------------------------- config errors: before anything runs


@pytest.mark.parametrize("argv, expected", [
    (["budget.particles=-3"], "budget.particles must be an integer >= 1"),
    (["sim.dt=0.5"], "sim.dt must be in (0, 0.02]"),
    (["vehicle.m_q=-1"], "vehicle.m_q"),
    (["-m", "budget.particles=-3,6"], "1 of 2 job(s) are invalid:\n  budget.particles=-3: budget.particles"),
    (["-m", "sim.dt=0.5", "seed=0,1"], "sim.dt must be in (0, 0.02] s (RK4 stability and accuracy), got 0.5 "
                                       "(every job of the sweep, 2)"),
    (["-m", "variant=classic,de", "budget.particles=3"], "1 of 2 job(s) are invalid:\n  variant=de: budget.particles"),
    (["sim.dt=abc"], "sim.dt=abc: Value 'abc' of type 'str' could not be converted to Float"),
    (["variant=foo"], "Could not find 'variant/foo'; Available options in 'variant': classic, cmaes, de, lhs, ngopt"),
    (["hydra/launcher=nope"], "Could not find 'hydra/launcher/nope'"),
    (["variant.name=foo"], "expected one of [classic, tviw, sapso, de, cmaes, random, lhs, ngopt]"),
    (["sim.dt=[1"], "cannot parse the override 'sim.dt=[1'"),
    (["variant=classic,tviw"], "To sweep over it, add --multirun"),
    (["experiment=paper", "seed=-1"], "seed must be an integer in [0, 2**63 - 1]"),
])
def test_every_config_error_is_found_before_anything_runs(argv, expected):
    flags = [a for a in argv if a == "-m"]  # flags first: Hydra's parser takes the overrides after them
    with pytest.raises(C.ConfigError) as e:
        R.plan(R.parse_args([*flags, *QUICK, *(a for a in argv if a != "-m")]))
    assert expected in str(e.value)


def test_a_config_error_exits_2_on_stderr_writes_nothing_and_imports_nothing_heavy(tmp_path):
    for argv in (["-m", "budget.particles=-3,6"], ["budget.particlez=3"], ["sim.dt=abc"]):
        p = cli([*argv, *QUICK], tmp_path, importtime=argv[0] == "-m")
        assert p.returncode == 2, (argv, p.stderr[-2000:])
        lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("import time:")]
        assert lines[0].startswith("pso_payload.run: config error: ") and "nothing was run or written" in lines[-1]
        assert p.stdout == ""
        assert written(tmp_path) == [], "a config error must not create outputs/ or multirun/"
        if argv[0] == "-m":
            assert not set(HEAVY) & imported(p.stderr), set(HEAVY) & imported(p.stderr)


# --------------------------------------------------------------------------- the sweep, as Hydra expands it


def test_the_plan_expands_the_sweep_like_hydras_basic_sweeper():
    p = R.plan(R.parse_args(["-m", "variant=classic,tviw", "seed=0,1", *QUICK]))
    assert p.mode == "multirun" and len(p.jobs) == 4
    assert p.subdirs == ["seed=0,variant=classic", "seed=1,variant=classic", "seed=0,variant=tviw",
                         "seed=1,variant=tviw"]  # Hydra's override_dirname (sorted keys; job.* excluded)
    assert p.names == p.subdirs
    # experiment=paper sweeps from config (multirun without -m); the command line wins over its params
    p = R.plan(R.parse_args(["experiment=paper", "seed=3,4", "budget.particles=6", "budget.iterations=2"]))
    assert p.mode == "multirun" and len(p.jobs) == 2 * len(str(C.compose(["experiment=paper"], return_hydra_config=True)
                                                                  .hydra.sweeper.params.variant).split(","))
    assert "budget.iterations=2,budget.particles=6,layout=paper,seed=3,variant=classic" in p.subdirs
    p = R.plan(R.parse_args([*QUICK, "seed=2"]))
    assert p.mode == "run" and p.subdirs == [""] and p.names == ["the run"]


# --------------------------------------------------------------------------- the summary


def test_number_formatting():
    assert sm.num(40.800000000000004, ".1f") == "40.8" and sm.qty(40.800000000000004, "s", ".1f") == "40.8 s"
    for missing in (None, float("nan"), float("inf"), "x", True):
        assert sm.num(missing) == "-" and sm.qty(missing, "s") == "-"
    assert sm.num(3, "d") == "3" and sm.num(3.0, "d") == "3"


def test_every_status_is_explained_and_ok_is_not_one():
    assert set(STATUS) | {"failed", "incomplete", "damaged", "running", "busy"} == set(sm.STATUS_MEANING)
    assert "ok" not in sm.STATUS_MEANING


def test_render_of_a_sweep_with_every_kind_of_job(tmp_path, fake_job):
    def job(name, **s):
        fake_job(tmp_path / name, s, seal=s["complete"])  # a finished job writes its outputs and manifest

    job("a", variant="classic", seed=0, layout="paper", status="timeout", J=123.456789, final_error_m=16.25,
        wall_time_s=2.04, complete=True, error=None, gains=dict.fromkeys(GAIN_NAMES, 0.5))
    job("b", variant="de", seed=1, layout="dense", status="failed", J=None, final_error_m=None, wall_time_s=0.01,
        complete=False, error="RuntimeError: could not place obstacle 22")
    (tmp_path / "c" / ".hydra").mkdir(parents=True)  # killed before its summary
    rows = sm.job_rows(tmp_path, ["a", "b", "c"])
    text = sm.render(rows, tmp_path, "multirun", reference=tmp_path / "no_best_known.json")  # no J*: no gap
    assert "3 job(s): 1 timeout, 1 failed, 1 incomplete" in text
    # delivered, J, gap to J*, final error, min clearance, wall
    assert re.search(r"a\s+classic\s+0\s+paper\s+timeout\s+no\s+123\.457\s+-\s+16\.2 m\s+-\s+2\.0 s", text)
    assert re.search(r"b\s+de\s+1\s+dense\s+failed\s+-\s+-\s+-\s+-\s+-\s+0\.0 s", text)
    assert "b: RuntimeError: could not place obstacle 22" in text and "c: no summary.json" in text
    assert "timeout = the horizon ended the flight before the payload settled" in text
    assert f"python -m pso_payload.runs {tmp_path}" in text and "--out reports/NAME" in text
    assert "pso_payload.view" not in text  # nothing was recorded
    assert not re.search(r"\bok\b", text)
    # each kind in its own words: a job killed before its summary did not finish, it is not said to have failed
    assert sm.failure_line(rows) == ("pso_payload.run: 1 of 3 job(s) failed, 1 did not finish (incomplete): "
                                     "b (failed); c (incomplete)")
    only_stopped = [r for r in rows if r.status != "failed"]
    assert sm.failure_line(only_stopped) == "pso_payload.run: 1 of 2 job(s) did not finish (incomplete): c (incomplete)"
    assert sm.failure_line([r for r in rows if r.status == "timeout"]) == ""  # a timeout is a flight's status
    assert [r.job for r in sm.job_rows(tmp_path, None)] == ["a", "b", "c"]  # unknown subdirs: found by scanning


def test_the_top_level_keys_of_a_config_error_include_experiment():
    with pytest.raises(C.ConfigError) as e:
        S.check_key("experimnt")
    assert "(did you mean 'experiment'?)" in str(e.value)
    assert str(e.value).endswith("valid keys under the top level: " + ", ".join([*S.schema_fields(S.PipelineConf),
                                                                                  "experiment"]))


def test_the_next_commands_paste_back_into_a_shell(tmp_path, fake_job):
    d = tmp_path / "my sweep" / "it's here"
    fake_job(d / "a", dict(variant="classic", seed=0, layout="paper", status="timeout", J=1.0, complete=True,
                           error=None, gains=dict.fromkeys(GAIN_NAMES, 0.5)))
    (d / "a" / RECORDING).write_bytes(b"")
    text = sm.render(sm.job_rows(d, ["a"]), d, "multirun")
    commands = [line.split("    #")[0].strip() for line in text[text.index("next:"):].splitlines()[1:]]
    assert [c.split()[2] for c in commands] == ["pso_payload.runs", "pso_payload.report", "pso_payload.view"]
    for c in commands:  # what a shell makes of the pasted line: the directory is one argument
        assert shlex.split(c)[3] == str(d / "a" if "view" in c else d), c


@pytest.mark.parametrize("launcher", ["basic", "joblib"])
def test_a_sweep_with_a_failed_job_goes_on_prints_the_summary_and_exits_1(tmp_path, launcher):
    d = tmp_path / "sweep"
    extra = ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"] if launcher == "joblib" else []
    p = cli(["-m", "layout.n_static=14,200", "layout.max_tries=50", *QUICK, "job.record=true", f"hydra.sweep.dir={d}",
             *extra], tmp_path)
    assert p.returncode == 1, p.stderr[-3000:]
    good, bad = "layout.max_tries=50,layout.n_static=14", "layout.max_tries=50,layout.n_static=200"
    s_good = read_summary(d / good)
    assert s_good.complete is True  # the other job went on
    st = s_good.status  # a quick job's best flight may or may not settle
    out = p.stdout[p.stdout.index("== pso_payload.run: sweep"):]
    assert out.startswith(f"== pso_payload.run: sweep sweep: 2 job(s): 1 {st}, 1 failed")
    assert re.search(rf"{re.escape(good)}\s+classic\s+0\s+paper\s+{st}\s+(yes|no)\b.*\s\d", out)
    assert re.search(rf"{re.escape(bad)}\s+classic\s+0\s+paper\s+failed\s+-", out)
    assert f"failed (1):\n  {bad}: RuntimeError: random_layout('paper'): could not place obstacle" in out
    assert f"{st} = " in out  # its status is explained
    for cmd in ("python -m pso_payload.runs sweep", "python -m pso_payload.report sweep --out reports/NAME",
                f"python -m pso_payload.view sweep/{good}"):
        assert cmd in out
    assert f"pso_payload.run: 1 of 2 job(s) failed: {bad} (failed)" in p.stderr
    log = p.stdout + p.stderr
    done = re.search(rf"done: classic seed=0 layout=paper: J=\S+ status={st} settling=(\d+\.\d s|-), final error "
                     r"[\d.e-]+ m, wall \d+\.\d s", log)
    assert done, log[-3000:]
    assert "failed: classic seed=0 layout=paper: RuntimeError" in log
    assert not re.search(r"\d\.\d{9,}", log), "unformatted float in a log line"
    assert not re.search(r"\bok\b", out)


def test_a_single_run_prints_its_summary_and_a_failed_one_exits_1(tmp_path):
    p = cli([*QUICK, "variant=de", "hydra.run.dir=good"], tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    out = p.stdout[p.stdout.index("== pso_payload.run: run good: 1 job(s)"):]
    assert re.search(r"de\s+0\s+paper\s+(reached|timeout|collision|diverged|stuck|swing)\s+(yes|no)\b.*\s\d", out)
    assert "python -m pso_payload.report good --out reports/NAME" in out
    p = cli([*QUICK, "layout.n_static=200", "layout.max_tries=50", "hydra.run.dir=bad"], tmp_path)
    assert p.returncode == 1
    assert "== pso_payload.run: run bad: 1 job(s): 1 failed" in p.stdout and "could not place obstacle" in p.stdout
    assert "pso_payload.run: 1 of 1 job(s) failed" in p.stderr
    assert read_summary(tmp_path / "bad").status == "failed"


def test_a_job_without_recording_never_imports_what_recording_needs(tmp_path):
    """rerun and scipy's rotations (~0.5-1 s a process) are imported only for a job that writes recording.rrd."""
    p = cli([*QUICK, f"hydra.run.dir={tmp_path / 'plain'}"], tmp_path, importtime=True)  # QUICK: job.record=false
    assert p.returncode == 0, p.stderr[-2000:]
    assert not {"rerun", "scipy.spatial.transform"} & imported(p.stderr)
    assert (tmp_path / "plain" / "summary.json").is_file() and not (tmp_path / "plain" / "recording.rrd").exists()
    p = cli(["experiment=quick", "job.progress=false", f"hydra.run.dir={tmp_path / 'recorded'}"], tmp_path,
            importtime=True)
    assert p.returncode == 0, p.stderr[-2000:]
    assert {"rerun", "scipy.spatial.transform"} <= imported(p.stderr)
    assert (tmp_path / "recorded" / "recording.rrd").is_file()
