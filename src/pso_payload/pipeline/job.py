"""One pipeline job: scenario -> optimiser on the closed loop -> recorded re-flight of the best gains -> outputs.

Called by Hydra (``task``, through ``python -m pso_payload.run``) in the job's output directory,
or directly (``run_job(cfg, out_dir)``). Outputs and their schemas: docs/pipeline.md.

The job directory is locked while the job runs (locks.py); a directory held by another live
process is skipped (``status: "locked"``). Resume: a job whose manifest (manifest.py, written
last) matches every file, whose ``summary.json`` says complete and has the same config hash, is
skipped. Otherwise the manifest and the old summary are removed first, stale temporary files are
cleaned, every file is written atomically, then ``summary.json`` and ``manifest.json`` last, so an
interrupted or damaged job is simply redone. A failing job (invalid value, infeasible layout, a
full disk, ...) writes a summary with ``complete: false, status: "failed", error: "..."`` (or, if
its directory cannot take it, a line in the sweep's ``failed_jobs.jsonl``) and, in a sweep, lets
the others go on.
"""

from __future__ import annotations

import logging
import os
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np
import pandas  # noqa: F401  # pyarrow's pandas shim, imported on first table build anyway
import rerun  # noqa: F401  # ~0.3 s import: process start-up (once per worker), not a per-job recording cost
from omegaconf import DictConfig

from .. import __version__
from . import hooks, lifetime, manifest, provenance, recording
from . import tracking as tk
from .config import ConfigError, JobSpec, build, config_hash, resolved_config
from .locks import JobLock, LockHeld
from .summary import job_name, num, qty

log = logging.getLogger(__name__)

SUMMARY_KEYS = (
    "variant", "seed", "layout", "gains", "J", "status", "settling_time_s", "min_clearance_m", "max_swing_rad",
    "final_error_m", "path_length_m", "wall_time_s", "fitness_time_s", "optimiser_time_s", "evaluations",
    "particles", "iterations", "tviw_schedule", "start", "target", "config_hash", "package_version", "git_commit",
    "complete", "error",
)


# --------------------------------------------------------------------------- environment


def configure_threads(requested: int | None = None) -> tuple[int, str]:
    """Set numba's thread count for this job; returns (threads, where the number came from).

    Order: ``job.threads``; NUMBA_NUM_THREADS (the joblib/loky launcher sets it to
    cores // workers in each worker); OMP_NUM_THREADS (Ray sets it from the task's num_cpus);
    SLURM_CPUS_PER_TASK; else every core numba sees.
    """
    import numba

    avail = int(numba.config.NUMBA_NUM_THREADS)
    n, source = avail, "all cores"
    if requested is not None:
        n, source = int(requested), "job.threads"
    else:
        for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "SLURM_CPUS_PER_TASK"):
            value = os.environ.get(var, "").strip()
            if value.isdigit() and int(value) > 0:
                n, source = int(value), var
                break
    if n < 1:
        raise ConfigError(f"job.threads must be an integer >= 1 or null, got {requested!r}")
    n = min(n, avail)
    numba.set_num_threads(n)
    return n, source


def git_commit() -> str | None:
    """The commit of the running code (``provenance.source_commit``): the git checkout's HEAD (``-dirty`` when
    src/, conf/ or pyproject.toml differ from it), else the commit recorded when the package was built, else None."""
    return provenance.source_commit()


# --------------------------------------------------------------------------- resume


def required_outputs(record: bool) -> tuple[str, ...]:
    return tk.OUTPUTS + ((tk.RECORDING,) if record else ())


def completed_summary(out_dir: Path, chash: str, record: bool) -> dict | None:
    """The summary of a complete earlier run with the same config hash and intact files, else None.

    Complete = the manifest (written last) lists every required output and ``summary.json``, each
    with the size and SHA-256 it has now; the summary is a JSON object saying ``complete: true``.
    """
    problems = manifest.check(out_dir, (tk.SUMMARY, *required_outputs(record)))
    if problems:
        if (out_dir / tk.MANIFEST).exists():
            log.warning("redo %s: %s", out_dir, "; ".join(problems))
        return None
    try:
        summary = tk.read_json(out_dir / tk.SUMMARY)
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or summary.get("complete") is not True or summary.get("config_hash") != chash:
        return None
    return summary


# --------------------------------------------------------------------------- the job


def _base_summary(cfg: DictConfig, spec: JobSpec | None, chash: str | None) -> dict[str, Any]:
    s: dict[str, Any] = dict.fromkeys(SUMMARY_KEYS)
    if spec is not None:
        s.update(variant=spec.variant, seed=spec.seed, layout=spec.layout, particles=spec.budget.particles,
                 iterations=spec.budget.iterations,
                 tviw_schedule=spec.optimiser.tviw_schedule if spec.variant == "tviw" else None)
    else:  # best effort from the raw config
        def get(path):
            node = cfg
            for part in path.split("."):
                node = node.get(part) if hasattr(node, "get") else None
            return getattr(node, "name", node) if node is not None else None

        s.update(variant=get("variant.name"), seed=get("seed"), layout=get("layout.name"),
                 particles=get("budget.particles"), iterations=get("budget.iterations"))
    s.update(config_hash=chash, package_version=__version__, git_commit=git_commit(), complete=False, error=None)
    return s


def _record_failure(out_dir: Path, summary: dict[str, Any]) -> None:
    """The failed summary into the job directory; if that fails too, a line in the sweep's failed_jobs.jsonl."""
    try:
        (out_dir / tk.MANIFEST).unlink(missing_ok=True)  # an older manifest would not match this summary
        tk.write_json(out_dir / tk.SUMMARY, summary)
        return
    except OSError as exc:
        log.error("could not write %s (%s: %s); recording the failure in %s", out_dir / tk.SUMMARY,
                  type(exc).__name__, exc, out_dir.parent / tk.FAILURES)
    try:
        tk.append_line(out_dir.parent / tk.FAILURES, {**summary, "job": out_dir.name, "job_dir": str(out_dir)})
    except OSError:
        log.exception("could not record the failure of %s anywhere but this log", out_dir)


def run_job(cfg: DictConfig, out_dir: str | os.PathLike, overrides: list[str] | None = None,
            prepare=None) -> dict[str, Any]:
    """Run (or skip) one job writing into ``out_dir``; returns the summary dict (also on failure).

    The job directory is locked for the whole job (locks.py); a job whose directory another live
    process holds is skipped and returned with ``status: "locked"`` (nothing is written).
    ``prepare(out_dir)`` runs first under the lock (the Hydra task writes ``.hydra/`` there).
    """
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    lifetime.watch_parent()  # a worker of a sweep ends with its driver
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        lock = JobLock(out_dir).acquire()
    except LockHeld as exc:
        log.warning("skip %s: %s", out_dir, exc)
        return {**_base_summary(cfg, None, None), "status": "locked", "error": f"LockHeld: {exc}"}
    except OSError as exc:  # the directory is not writable: record it elsewhere, the sweep goes on
        summary = _base_summary(cfg, None, None)
        summary.update(status="failed", error=f"{type(exc).__name__}: job directory not writable: {exc}",
                       wall_time_s=time.perf_counter() - t_start, overrides=list(overrides or []))
        log.error("failed: %s: %s", job_name(summary["variant"], summary["seed"], summary["layout"]), summary["error"])
        _record_failure(out_dir, summary)
        return summary
    with lock:
        return _locked_job(cfg, out_dir, overrides, t_start, prepare)


def _locked_job(cfg: DictConfig, out_dir: Path, overrides, t_start: float, prepare) -> dict[str, Any]:
    spec: JobSpec | None = None
    chash: str | None = None
    try:
        if prepare is not None:
            prepare(out_dir)
        chash = config_hash(cfg)
        spec = build(cfg)  # validation: fails before any simulation
        job = cfg.get("job", {}) or {}
        record = bool(job.get("record", True))
        if job.get("resume", True):
            done = completed_summary(out_dir, chash, record)
            if done is not None:
                log.info("skip %s: complete outputs exist for config %s", out_dir, chash)
                return done
        (out_dir / tk.MANIFEST).unlink(missing_ok=True)  # first: from here on the job is incomplete
        (out_dir / tk.SUMMARY).unlink(missing_ok=True)
        tk.clean_tmp(out_dir, (tk.MANIFEST, tk.SUMMARY, *required_outputs(True)))  # under the lock: writers gone
        threads, source = configure_threads(job.get("threads"))
        log.info("job %s seed=%d layout=%s: %d particles x %d iterations, dt=%g s, horizon=%g s, "
                 "%d numba thread(s) (%s), config %s -> %s", spec.variant, spec.seed, spec.layout,
                 spec.budget.particles, spec.budget.iterations, spec.sim.dt, spec.sim.horizon, threads, source, chash,
                 out_dir)
        summary = _base_summary(cfg, spec, chash)
        summary["config"] = resolved_config(cfg)
        return _execute(spec, chash, out_dir, record, bool(job.get("progress", True)), overrides, t_start, summary)
    except Exception as exc:  # recorded, never raised: one failing job must not stop a sweep
        summary = _base_summary(cfg, spec, chash)
        summary.update(status="failed", complete=False, error=f"{type(exc).__name__}: {exc}",
                       wall_time_s=time.perf_counter() - t_start, overrides=list(overrides or []))
        name = job_name(summary["variant"], summary["seed"], summary["layout"])
        if isinstance(exc, ConfigError):  # the message says it all
            log.error("failed: %s: %s", name, summary["error"])
        else:
            log.error("failed: %s: %s\n%s", name, summary["error"], traceback.format_exc())
        _record_failure(out_dir, summary)
        return summary


def _execute(spec: JobSpec, chash: str, out_dir: Path, record: bool, progress: bool, overrides, t_start: float,
             summary: dict[str, Any]) -> dict[str, Any]:
    from tqdm import tqdm

    from ..optim.registry import optimise
    from ..sim.assess import assess
    from ..sim.closed_loop import simulate
    from ..sim.fitness import make_fitness
    from ..sim.settings import GAIN_BOUNDS, GAIN_NAMES, STATUS

    scenarios = spec.training_scenarios()
    scenario = scenarios[0]  # recorded and described below; the objective is over all of them
    sc_cfg = spec.scenario_config
    fitness = make_fitness(scenarios, setup=spec.setup(), aggregate=sc_cfg.aggregate, alpha=sc_cfg.alpha)
    bounds = np.array([GAIN_BOUNDS] * len(GAIN_NAMES), dtype=np.float64)
    K = spec.budget.iterations
    every = max(1, K // 10)
    name = job_name(spec.variant, spec.seed, spec.layout)
    bar = tqdm(total=K, desc=f"{spec.variant} seed={spec.seed} {spec.layout}", unit="it", leave=False,
               disable=True if not progress else None, file=sys.stderr)
    quiet = bar.disable

    def callback(k, rec):
        bar.update(1)
        bar.set_postfix(gbest=f"{rec.gbest:.6g}", refresh=False)
        if quiet and (k % every == 0 or k == K - 1):
            log.info("%s: iteration %d/%d: gbest %s, mean %s, diversity %s", name, k + 1, K, num(rec.gbest, ".6g"),
                     num(rec.mean_fitness, ".6g"), num(rec.diversity, ".3g"))

    try:
        result = optimise(spec.optimiser, fitness, bounds, spec.budget, np.random.default_rng(spec.seed), callback)
    finally:
        bar.close()
    t_opt = time.perf_counter()

    best = np.asarray(result.best_position, dtype=np.float64)
    final = simulate(scenario, best[None, :], setup=spec.setup(), record=[0])
    traj = final.trajectories[0]
    assessment = assess(best, scenarios, spec.setup(), sc_cfg.aggregate, sc_cfg.alpha)
    t_replay = time.perf_counter()

    meta = {"config_hash": chash, "variant": spec.variant, "seed": str(spec.seed), "layout": spec.layout}
    t0 = time.perf_counter()
    tk.write_table(out_dir / tk.TRAJECTORY, tk.trajectory_table(traj, meta))
    tk.write_table(out_dir / tk.CONVERGENCE, tk.convergence_table(result, spec.variant, spec.seed, spec.layout))
    tk.write_table(out_dir / tk.PARTICLES, tk.particles_table(result))
    tk.write_table(out_dir / tk.OBSTACLES, tk.obstacles_table(scenario.obstacles, spec.sim.horizon,
                                                              float(final.t_end[0])))
    t_parquet = time.perf_counter() - t0
    t_rrd = 0.0
    if record:
        t0 = time.perf_counter()
        recording.write_recording(out_dir / tk.RECORDING, scenario, traj, result,
                           payload_radius=spec.vehicle.payload_radius, body_radius=spec.vehicle.body_radius,
                           recording_id=chash, title=f"{spec.variant} seed {spec.seed} {spec.layout}")
        t_rrd = time.perf_counter() - t0
    else:
        (out_dir / tk.RECORDING).unlink(missing_ok=True)

    status = STATUS[int(final.status[0])]
    summary.update(
        gains=dict(zip(GAIN_NAMES, map(float, best))), J=float(final.J[0]), status=status,
        settling_time_s=float(final.settling_time[0]), min_clearance_m=float(final.min_clearance[0]),
        max_swing_rad=float(final.max_swing[0]), final_error_m=float(final.final_error[0]),
        path_length_m=float(final.path_length[0]), fitness_time_s=float(result.fitness_time),
        optimiser_time_s=float(result.optimiser_time), evaluations=int(result.evaluations),
        start=scenario.start.tolist(), target=scenario.target.tolist(), complete=True, error=None,
        # extras (not part of the fixed schema; the runs table keeps them)
        best_fitness=float(result.best_fitness), layout_seed=scenario.seed, n_obstacles=scenario.obstacles.n,
        max_tilt_rad=float(final.max_tilt[0]), t_end_s=float(final.t_end[0]), nan_count=int(result.nan_count),
        optimise_time_s=t_opt - t_start, replay_time_s=t_replay - t_opt, parquet_time_s=t_parquet,
        recording_time_s=t_rrd, dt_s=spec.sim.dt, horizon_s=spec.sim.horizon, overrides=list(overrides or []),
        pruned_evaluations=int(np.sum(~result.exact)), cost=spec.cost.kind, train_scenarios=len(scenarios),
        flight_steps=int(fitness.steps), pruned_flight_steps=int(fitness.pruned_steps),
        collision_margin_m=spec.sim.collision_margin, optimiser_info=result.info or {},
        **assessment,
    )
    summary["wall_time_s"] = time.perf_counter() - t_start
    tk.write_json(out_dir / tk.SUMMARY, summary)
    manifest.write(out_dir, (tk.SUMMARY, *required_outputs(record)), chash)  # last: the completion marker
    log.info("done: %s: J=%s status=%s settling=%s, final error %s, wall %s (recording %s, parquet %s)", name,
             num(summary["J"], ".6g"), status, qty(summary["settling_time_s"], "s", ".1f"),
             qty(summary["final_error_m"], "m", ".3g"), qty(summary["wall_time_s"], "s", ".1f"),
             qty(t_rrd, "s", ".2f"), qty(t_parquet, "s", ".2f"))
    return summary


def task(cfg: DictConfig) -> dict[str, Any]:
    """Hydra task function (see pso_payload.run): one job in Hydra's output directory."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    # hydra.output_subdir is null: the job writes .hydra/ itself, under its lock (hooks.py)
    summary = run_job(cfg, Path(hc.runtime.output_dir), overrides=list(hc.overrides.task),
                      prepare=lambda d: hooks.save_hydra_files(d, cfg))
    if not summary.get("complete") and hc.mode != RunMode.MULTIRUN:
        sys.exit(1)  # a single failed run is an error for the shell; a sweep goes on
    return summary
