"""Running a planned study: its sweeps, the held-out evaluation step, its report; one subprocess wrapper.

Every stage is a command of this package run as a subprocess in the study's root directory
(:func:`stage`): ``python -m pso_payload.run -m ...`` per sweep, ``python -m pso_payload.evaluate``
(studies with an ``evaluate`` step) and the report CLI of ``report.module``. Exit status: a sweep
or evaluation that exits 1 (some jobs failed: the report lists them) does not stop the study, which
then exits 1; any other failure stops it with that status; the report's status is the study's.

``report.args`` (a list), ``report.options`` (``{flag: value}``; null or false: left out, true:
the flag alone, a list: comma-joined) and ``report.repeated`` (``{flag: list}``: the flag once per
element) may use ``{inputs}`` (the sweep directories that exist, then
the reused job directories: one argument each), ``{sweep:NAME}`` (that sweep's directory; left out when it plans no job),
``{command}`` (the command that started the study) and ``{sweep_minutes}`` (the sweeps' time, null
with ``--skip-sweep``).
"""

from __future__ import annotations

import shlex
import subprocess
import sys
import time
from pathlib import Path

from . import cost, reuse
from .spec import Study, Sweep


def stage(cmd: list[str], cwd: Path) -> int:
    """Print and run one stage; its exit status."""
    print("+", shlex.join(map(str, cmd)), flush=True)
    return subprocess.run([str(c) for c in cmd], cwd=cwd).returncode


def sweep_command(study: Study, sw: Sweep) -> list[str]:
    """The sweep's ``pso_payload.run -m`` command. The joblib pool has ``min(workers, jobs)`` processes: joblib gives
    each worker cores // n_jobs numba threads, so a sweep of fewer jobs than workers (e.g. ``reference`` on one
    layout) would otherwise leave cores idle; one job runs in the driver process on every core."""
    c = study.cfg
    pool = [f"hydra.launcher.n_jobs={max(1, min(int(c['workers']), sw.size()))}"] if c["launcher"] == "joblib" else []
    return [sys.executable, "-m", "pso_payload.run", "-m", *sw.overrides(), f"hydra/launcher={c['launcher']}", *pool,
            f"hydra.sweep.dir={sw.dir}", "job.progress=false", *([] if c["record"] else ["job.record=false"]),
            *study.hydra_overrides]


def _fill(text: str, values: dict) -> list[str] | str | None:
    if text == "{inputs}":
        return [str(p) for p in values["inputs"]]
    if text.startswith("{sweep:") and text.endswith("}"):  # a sweep with no planned job: left out
        d = values["sweeps"].get(text[7:-1])
        return None if d is None else str(d)
    if text in ("{command}", "{sweep_minutes}"):
        v = values[text[1:-1]]
        return None if v is None else str(v)
    return text


def report_command(study: Study, values: dict) -> list[str]:
    rep = study.cfg["report"]
    args: list[str] = []
    for a in rep.get("args") or []:
        v = _fill(str(a), values)
        args += v if isinstance(v, list) else ([v] if v is not None else [])
    for flag, value in (rep.get("options") or {}).items():
        if isinstance(value, list):  # comma-joined; an empty list is left out
            value = ",".join(map(str, value)) or None
        value = _fill(str(value), values) if isinstance(value, str) else value
        if value is True:
            args.append(flag)
        elif value is not None and value is not False:
            args += [flag, str(value)]
    for flag, values in (rep.get("repeated") or {}).items():
        args += [a for v in values or [] for a in (flag, str(v))]
    return [sys.executable, "-m", str(rep["module"]), *args]


def recorded_jobs(jobs: list, variants: list[str]) -> set[Path]:
    """One job (of ``jobdir.JobRecord``s) per layout family whose held-out flights are recorded: the largest K,
    the first variant, the lowest seed."""
    best: dict[str, tuple] = {}
    for r in jobs:
        s = r.summary
        key = (-int(s.train_scenarios or 1), variants.index(s.variant) if s.variant in variants else len(variants),
               int(s.seed or 0), str(r.dir))
        if str(s.layout) not in best or key < best[str(s.layout)][0]:
            best[str(s.layout)] = (key, r.dir)
    return {d for _, d in best.values()}


def evaluate(study: Study, inputs: list[Path]) -> bool:
    """The held-out evaluation of every complete job (``evaluate``: scenarios, force); True if a call failed."""
    from ..jobdir import iter_jobs

    ev = study.cfg["evaluate"]
    jobs = [r for r in iter_jobs(inputs) if r.complete]
    if not jobs:
        print(f"{study.name} study: no complete job under {', '.join(map(str, inputs))}", file=sys.stderr)
        return True
    variants = list(dict.fromkeys(j["variant"] for sw in study.sweeps for j in sw.jobs() if "variant" in j))
    rec = recorded_jobs(jobs, variants)
    common = ["--scenarios", str(ev["scenarios"]), *(["--force"] if ev.get("force") else [])]
    plain = [str(r.dir) for r in jobs if r.dir not in rec]
    failed = bool(plain) and stage([sys.executable, "-m", "pso_payload.evaluate", *plain, *common], study.root) != 0
    return stage([sys.executable, "-m", "pso_payload.evaluate", *map(str, sorted(rec)), *common, "--record"],
                 study.root) != 0 or failed


def run(study: Study, command: str, reuse_dirs=(), skip_sweep: bool = False, dry_run: bool = False) -> int:
    """Print the plan and its cost, then (unless ``dry_run``) run the sweeps, the evaluation and the report."""
    sweeps, reused = list(study.sweeps), []
    if reuse_dirs:
        sweeps, reused = reuse.split_reused(sweeps, reuse.index([study.path(d) for d in reuse_dirs]))
    text, _ = cost.lines(study, sweeps)
    print("\n".join(text[:-1]))
    if reuse_dirs:
        print(f"reused: {len(reused)} complete jobs of identical config from {', '.join(map(str, reuse_dirs))}")
    for n in study.notes:
        print("note:", n)
    print(text[-1], flush=True)
    if dry_run:
        values = {"inputs": [s.dir for s in study.sweeps], "sweeps": {s.name: s.dir for s in study.sweeps},
                  "command": command, "sweep_minutes": None}
        print("report:", shlex.join(["python", *map(str, report_command(study, values)[1:])]))
        return 0
    if not skip_sweep:
        reuse.preflight(sweeps)
    t0 = time.perf_counter()
    times, failed = {}, False
    if not skip_sweep:
        for sw in sweeps:
            t = time.perf_counter()
            code = stage(sweep_command(study, sw), study.root)
            if code not in (0, 1):
                return code
            failed |= code == 1
            times[f"sweep {sw.name}"] = times.get(f"sweep {sw.name}", 0.0) + time.perf_counter() - t
    minutes = None if skip_sweep else round((time.perf_counter() - t0) / 60, 1)
    inputs = [d for d in study.dirs if d.is_dir()] + reused
    if not inputs:
        print(f"{study.name} study: no sweep directory under {study.path(study.cfg['sweep_dir'])}", file=sys.stderr)
        return 2
    if study.cfg.get("evaluate"):
        t = time.perf_counter()
        failed |= evaluate(study, [d for d in study.dirs if d.is_dir()])
        times["evaluation"] = time.perf_counter() - t
    t = time.perf_counter()
    values = {"inputs": inputs, "sweeps": {s.name: s.dir for s in study.sweeps}, "command": command,
              "sweep_minutes": minutes}
    code = stage(report_command(study, values), study.root)
    times["report"] = time.perf_counter() - t
    total = time.perf_counter() - t0
    print(f"{study.name} study: " + ", ".join(f"{k} {v / 60:.1f} min" for k, v in times.items())
          + f"; total {total / 60:.1f} min ({total:.0f} s) -> {study.cfg['out']}/README.md"
          + (" (some jobs or evaluations failed: see the report's not-used table)" if failed else ""))
    return code or (1 if failed else 0)
