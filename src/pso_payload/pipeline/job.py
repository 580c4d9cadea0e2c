"""One pipeline job: scenario -> optimiser on the closed loop -> recorded re-flight of the best gains -> outputs.

Called by Hydra (``task``, through ``python -m pso_payload.run``) in the job's output directory,
or directly (``run_job(cfg, out_dir)``). Outputs and their schemas: docs/pipeline.md.

The job directory is locked while the job runs (locks.py, the lock names the config hash); a
directory held by another live process is skipped: ``status: "locked"`` when that process runs the
same config, ``"busy"`` (recorded in the sweep's ``busy_jobs.jsonl``: not run) when it runs another.
Resume: a complete job (jobdir.read_job: the manifest, written last, matches every file and
``.hydra/config.yaml``, the summary agrees with convergence.parquet) with the same config hash is
skipped and its ``.hydra/`` left as it is. Otherwise the manifest and the old summary are removed
first, ``.hydra/`` is written, stale temporary files are cleaned, every file is written atomically,
then ``summary.json`` and ``manifest.json`` last, so an interrupted or damaged job is simply redone.
A failing job (invalid value, infeasible layout, a full disk, ...) writes a summary with
``complete: false, status: "failed", error: "..."`` (or, if its directory cannot take it, a line in
the sweep's ``failed_jobs.jsonl``) and, in a sweep, lets the others go on.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import pandas  # noqa: F401  # pyarrow's pandas shim, imported on first table build anyway
from omegaconf import DictConfig

from .. import __version__
from . import hooks, lifetime, provenance, recording
from . import jobfiles as jf
from . import journal as jr
from .config import ConfigError, JobSpec, build, config_hash, resolved_config
from .lifetime import check_termination
from .console import job_name, num, qty
from .jobdir import (BUSY, CONVERGENCE, FAILURES, HYDRA_CONFIG, HYDRA_DIR, HYDRA_FILES, MANIFEST, OBSTACLES, PARTICLES,
                     RECORDING, SUMMARY, TRAJECTORY, BusyRecord, JobSummary, outputs, read_job)
from .locks import JobLock, LockHeld

log = logging.getLogger(__name__)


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


def completed_summary(out_dir: Path, chash: str, record: bool) -> JobSummary | None:
    """The summary of a complete earlier run with the same config hash and intact files, else None.

    Complete = jobdir.read_job says so with every output of ``job.record = record`` required."""
    rec = read_job(out_dir, required=outputs(record))
    if not rec.complete:
        if (out_dir / MANIFEST).exists():
            log.warning("redo %s: %s", out_dir, rec.reason)
        return None
    return rec.summary if rec.summary.config_hash == chash else None


# --------------------------------------------------------------------------- the job


def _base_summary(cfg: DictConfig, spec: JobSpec | None, chash: str | None) -> JobSummary:
    if spec is not None:
        s = JobSummary(variant=spec.variant, seed=spec.seed, layout=spec.layout, particles=spec.budget.particles,
                       iterations=spec.budget.iterations,
                       tviw_schedule=spec.optimiser.tviw_schedule if spec.variant == "tviw" else None)
    else:  # best effort from the raw config
        def get(path):
            node = cfg
            for part in path.split("."):
                node = node.get(part) if hasattr(node, "get") else None
            return getattr(node, "name", node) if node is not None else None

        s = JobSummary(variant=get("variant.name"), seed=get("seed"), layout=get("layout.name"),
                       particles=get("budget.particles"), iterations=get("budget.iterations"))
    s.config_hash, s.package_version, s.git_commit = chash, __version__, git_commit()
    return s


def _record_failure(out_dir: Path, summary: JobSummary) -> None:
    """The failed summary into the job directory; if that fails too, a line in the sweep's failed_jobs.jsonl."""
    try:
        (out_dir / MANIFEST).unlink(missing_ok=True)  # an older manifest would not match this summary
        jf.write_json(out_dir / SUMMARY, summary.to_dict())
        return
    except OSError as exc:
        log.error("could not write %s (%s: %s); recording the failure in %s", out_dir / SUMMARY,
                  type(exc).__name__, exc, out_dir.parent / FAILURES)
    try:
        jf.append_line(out_dir.parent / FAILURES, {**summary.to_dict(), "job": out_dir.name, "job_dir": str(out_dir)})
    except OSError:
        log.exception("could not record the failure of %s anywhere but this log", out_dir)


def record_lost_worker(cfg, out_dir: Path, reason: str) -> None:
    """The failed summary of a job whose worker process died running it (pipeline/pool.py): status failed,
    ``reason`` as its error, the config hash of ``cfg`` (its task config) so resume runs it again."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.create(cfg) if not isinstance(cfg, DictConfig) else cfg
    s = _base_summary(cfg, None, config_hash(cfg))
    s.status, s.error = "failed", f"WorkerLost: {reason}"
    out_dir.mkdir(parents=True, exist_ok=True)
    _record_failure(out_dir, s)


def _skipped(cfg: DictConfig, out_dir: Path, chash: str | None, exc: LockHeld) -> JobSummary:
    """The summary of a job whose directory another live process holds: ``locked`` when that process runs the same
    config (it writes this job's outputs), else ``busy`` (not run; recorded in the sweep's busy_jobs.jsonl)."""
    s = _base_summary(cfg, None, chash)
    if exc.config_hash is None or exc.config_hash == chash:
        log.warning("skip %s: %s", out_dir, exc)
        s.status, s.error = "locked", f"LockHeld: {exc}"
        return s
    s.status = "busy"
    s.error = f"busy, not run: locked by {exc.holder} (this job: config {chash})"
    log.error("not run: %s: %s", out_dir, s.error)
    try:
        jf.append_line(out_dir.parent / BUSY, dataclasses.asdict(BusyRecord(out_dir.name, str(out_dir), chash,
                                                                            exc.holder, time.time())))
    except OSError:
        log.exception("could not record in %s that %s was not run", out_dir.parent / BUSY, out_dir)
    return s


def preload_recording(cfg) -> None:
    """Import what writing recording.rrd needs (rerun, scipy's rotations: ~0.5-1 s, once per process) before a
    recording job's clock starts, so its recording time is the writing alone; a job with ``job.record=false``
    never imports them."""
    try:
        record = bool((cfg.get("job", {}) or {}).get("record", True))
    except Exception:  # noqa: BLE001 (a broken config fails in the job, under its lock)
        record = True
    if record:
        import rerun  # noqa: F401
        from scipy.spatial.transform import Rotation  # noqa: F401


def run_job(cfg: DictConfig, out_dir: str | os.PathLike, overrides: list[str] | None = None,
            prepare=None) -> JobSummary:
    """Run (or skip) one job writing into ``out_dir``; returns its summary (also on failure).

    The job directory is locked for the whole job (locks.py); a job whose directory another live
    process holds is skipped and returned with ``status`` ``locked`` or ``busy`` (:func:`_skipped`; nothing is
    written into it). ``prepare(out_dir)`` runs under the lock before the job writes anything (the Hydra task
    writes ``.hydra/`` there); not for a job resume keeps.
    """
    preload_recording(cfg)
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    lifetime.watch_parent()  # a worker of a sweep ends with its driver
    try:
        chash = config_hash(cfg)
    except Exception:  # noqa: BLE001 (recorded as the job's failure under the lock)
        chash = None
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        lock = JobLock(out_dir, chash).acquire()
    except LockHeld as exc:
        return _skipped(cfg, out_dir, chash, exc)
    except OSError as exc:  # the directory is not writable: record it elsewhere, the sweep goes on
        summary = _base_summary(cfg, None, None)
        summary.status, summary.error = "failed", f"{type(exc).__name__}: job directory not writable: {exc}"
        summary.wall_time_s, summary.overrides = time.perf_counter() - t_start, list(overrides or [])
        log.error("failed: %s: %s", job_name(summary.variant, summary.seed, summary.layout), summary.error)
        _record_failure(out_dir, summary)
        return summary
    with lock:
        return _locked_job(cfg, out_dir, overrides, t_start, prepare)


def _locked_job(cfg: DictConfig, out_dir: Path, overrides, t_start: float, prepare) -> JobSummary:
    spec: JobSpec | None = None
    chash: str | None = None
    try:
        chash = config_hash(cfg)
        job = cfg.get("job", {}) or {}
        record = bool(job.get("record", True))
        journal = bool(job.get("journal", True))
        if not job.get("resume", True):
            (out_dir / jr.JOURNAL).unlink(missing_ok=True)  # a job run anew does not replay an old run
        else:
            done = completed_summary(out_dir, chash, record)
            if done is not None:
                log.info("skip %s: complete outputs exist for config %s", out_dir, chash)
                return done
        (out_dir / MANIFEST).unlink(missing_ok=True)  # first: from here on the job is incomplete
        (out_dir / SUMMARY).unlink(missing_ok=True)
        if prepare is not None:
            prepare(out_dir)
        spec = build(cfg)  # validation: fails before any simulation
        jf.clean_tmp(out_dir, (MANIFEST, SUMMARY, *outputs(True)))  # under the lock: writers gone
        jf.clean_tmp(out_dir / HYDRA_DIR, HYDRA_FILES)  # .hydra/ of a writer killed mid-write (prepare wrote its own)
        threads, source = configure_threads(job.get("threads"))
        horizon = f"{spec.sim.horizon:g} s" if spec.sim.horizon_mode == "fixed" else "per scenario"
        log.info("job %s seed=%d layout=%s: %d particles x %d iterations, dt=%g s, horizon %s, "
                 "%d numba thread(s) (%s), config %s -> %s", spec.variant, spec.seed, spec.layout,
                 spec.budget.particles, spec.budget.iterations, spec.sim.dt, horizon, threads, source, chash,
                 out_dir)
        summary = _base_summary(cfg, spec, chash)
        summary.config = resolved_config(cfg)
        return _execute(spec, chash, out_dir, record, bool(job.get("progress", True)), overrides, t_start, summary,
                        journal)
    except Exception as exc:  # recorded, never raised: one failing job must not stop a sweep
        summary = _base_summary(cfg, spec, chash)
        summary.status, summary.error = "failed", f"{type(exc).__name__}: {exc}"
        summary.wall_time_s, summary.overrides = time.perf_counter() - t_start, list(overrides or [])
        name = job_name(summary.variant, summary.seed, summary.layout)
        if isinstance(exc, ConfigError):  # the message says it all
            log.error("failed: %s: %s", name, summary.error)
        else:
            log.error("failed: %s: %s\n%s", name, summary.error, traceback.format_exc())
        _record_failure(out_dir, summary)
        return summary


def _execute(spec: JobSpec, chash: str, out_dir: Path, record: bool, progress: bool, overrides, t_start: float,
             summary: JobSummary, journal: bool = True) -> JobSummary:
    from tqdm import tqdm

    from ..optim.registry import optimise
    from ..sim.assess import assess
    from ..sim.closed_loop import simulate
    from ..sim.fitness import make_fitness
    from ..sim.statuses import STATUS
    from ..sim.tuned import gain_names

    scenarios = spec.training_scenarios()
    scenario = scenarios[0]  # recorded and described below; the objective is over all of them
    sc_cfg = spec.scenario_config
    space = spec.space  # the optimiser searches space.box(); the fitness and every output take gains
    gain_bounds = space.gain_bounds
    fitness = make_fitness(scenarios, setup=spec.setup(), aggregate=sc_cfg.aggregate, alpha=sc_cfg.alpha,
                           gain_bounds=gain_bounds)
    K = spec.budget.iterations
    every = max(1, K // 10)
    name = job_name(spec.variant, spec.seed, spec.layout)
    bar = tqdm(total=K, desc=f"{spec.variant} seed={spec.seed} {spec.layout}", unit="it", leave=False,
               disable=True if not progress else None, file=sys.stderr)
    quiet = bar.disable

    def callback(k, rec):
        check_termination()  # a SIGTERM of the driver that the compiler's C callback swallowed (lifetime.py)
        bar.update(1)
        bar.set_postfix(gbest=f"{rec.gbest:.6g}", refresh=False)
        if quiet and (k % every == 0 or k == K - 1):
            log.info("%s: iteration %d/%d: gbest %s, mean %s, diversity %s", name, k + 1, K, num(rec.gbest, ".6g"),
                     num(rec.mean_fitness, ".6g"), num(rec.diversity, ".3g"))

    objective = space.wrap(fitness)
    if journal:  # a killed run of this job left its fitness calls here: they are replayed, not flown again
        head = jr.header(chash, jr.code_fingerprint(), spec.budget.particles, space.box().shape[0])
        objective = jr.JournalFitness(objective, out_dir / jr.JOURNAL, head, counters=fitness)
        if objective.status != "none":
            log.info("%s: journal %s: %s (%d iterations)", name, out_dir / jr.JOURNAL, objective.status,
                     objective.journalled)
    try:
        result = optimise(spec.optimiser, objective, space.box(), spec.budget,
                          np.random.default_rng(spec.seed), callback)
    finally:
        bar.close()
        if journal:
            objective.close()
    replayed = objective.replayed if journal else None
    if replayed:
        log.info("%s: %d of %d iterations replayed from the journal of a killed run, %d flown", name, replayed,
                 result.gbest.size, result.gbest.size - replayed)
    result = space.result_in_gains(result)  # once: the tables, the recording and the summary read gains
    t_opt = time.perf_counter()

    best = np.asarray(result.best_position, dtype=np.float64)
    final = simulate(scenario, best[None, :], setup=spec.setup(), record=[0], gain_bounds=gain_bounds)
    traj = final.trajectories[0]
    assessment = assess(best, scenarios, spec.setup(), sc_cfg.aggregate, sc_cfg.alpha, gain_bounds=gain_bounds)
    t_replay = time.perf_counter()

    meta = {"config_hash": chash, "variant": spec.variant, "seed": str(spec.seed), "layout": spec.layout}
    t0 = time.perf_counter()
    jf.write_table(out_dir / TRAJECTORY, jf.trajectory_table(traj, meta))
    jf.write_table(out_dir / CONVERGENCE, jf.convergence_table(result, spec.variant, spec.seed, spec.layout))
    jf.write_table(out_dir / PARTICLES, jf.particles_table(result, gain_names(spec.planner.tune)))
    jf.write_table(out_dir / OBSTACLES, jf.obstacles_table(scenario.obstacles, float(final.horizon[0]),
                                                           float(final.t_end[0])))
    t_parquet = time.perf_counter() - t0
    t_rrd = 0.0
    if record:
        t0 = time.perf_counter()
        recording.write_recording(out_dir / RECORDING, scenario, traj, result,
                           payload_radius=spec.vehicle.payload_radius, body_radius=spec.vehicle.body_radius,
                           recording_id=chash, title=f"{spec.variant} seed {spec.seed} {spec.layout}")
        t_rrd = time.perf_counter() - t0
    else:
        (out_dir / RECORDING).unlink(missing_ok=True)

    status = STATUS[int(final.status[0])]
    names = gain_names(spec.planner.tune)
    summary = dataclasses.replace(
        summary, gains=dict(zip(names, map(float, best))), gain_names=list(names), J=float(final.J[0]), status=status,
        settling_time_s=float(final.settling_time[0]), min_clearance_m=float(final.min_clearance[0]),
        max_swing_rad=float(final.max_swing[0]), final_error_m=float(final.final_error[0]),
        path_length_m=float(final.path_length[0]), fitness_time_s=float(result.fitness_time),
        optimiser_time_s=float(result.optimiser_time), evaluations=int(result.evaluations),
        start=scenario.start.tolist(), target=scenario.target.tolist(), complete=True, error=None,
        best_fitness=float(result.best_fitness), layout_seed=scenario.seed, n_obstacles=scenario.obstacles.n,
        max_tilt_rad=float(final.max_tilt[0]), t_end_s=float(final.t_end[0]), nan_count=int(result.nan_count),
        optimise_time_s=t_opt - t_start, replay_time_s=t_replay - t_opt, parquet_time_s=t_parquet,
        recording_time_s=t_rrd, dt_s=spec.sim.dt, horizon_s=float(final.horizon[0]), overrides=list(overrides or []),
        pruned_evaluations=int(np.sum(~result.exact)), journal_replayed=replayed, cost=spec.cost.kind, train_scenarios=len(scenarios),
        flight_steps=int(fitness.steps), pruned_flight_steps=int(fitness.pruned_steps),
        collision_margin_m=spec.sim.collision_margin, optimiser_info=result.info or {},
        objective=assessment["objective"], J_fine_step=assessment["J_ref"],
        J_fine_step_rel_error=assessment["J_rel_error"], fine_step_s=assessment["reference_dt_s"],
        status_fine_step=assessment["status_fine_step"], swing_cost=assessment["swing_cost"],
        J_fine_plant=assessment["J_fine_plant"], J_fine_plant_rel_error=assessment["J_fine_plant_rel_error"],
        status_fine_plant=assessment["status_fine_plant"],
        train_status_fine_step=assessment.get("train_status_fine_step"),
        train_horizon_s=assessment.get("train_horizon_s"),
        J_time=assessment["J_time"], barrier_s=assessment["barrier_s"], J_floor=assessment["J_floor"],
        floor_share=assessment["floor_share"], train_J=assessment.get("train_J"),
        train_status=assessment.get("train_status"), train_seeds=assessment.get("train_seeds"),
        search_space=space.kind, gain_lower=list(space.lower), gain_upper=list(space.upper),
    )
    summary.wall_time_s = time.perf_counter() - t_start
    jf.write_json(out_dir / SUMMARY, summary.to_dict())
    sealed = (SUMMARY, *outputs(record), *((HYDRA_CONFIG,) if (out_dir / HYDRA_CONFIG).is_file() else ()))
    jf.write_manifest(out_dir, sealed, chash)  # last: the completion marker
    (out_dir / jr.JOURNAL).unlink(missing_ok=True)  # the outputs hold every batch now
    log.info("done: %s: J=%s status=%s settling=%s, final error %s, wall %s (recording %s, parquet %s)", name,
             num(summary.J, ".6g"), status, qty(summary.settling_time_s, "s", ".1f"),
             qty(summary.final_error_m, "m", ".3g"), qty(summary.wall_time_s, "s", ".1f"),
             qty(t_rrd, "s", ".2f"), qty(t_parquet, "s", ".2f"))
    return summary


def task(cfg: DictConfig) -> JobSummary:
    """Hydra task function (see pso_payload.run): one job in Hydra's output directory."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    # hydra.output_subdir is null: the job writes .hydra/ itself, under its lock (hooks.py)
    summary = run_job(cfg, Path(hc.runtime.output_dir), overrides=list(hc.overrides.task),
                      prepare=lambda d: hooks.save_hydra_files(d, cfg))
    if not summary.complete and hc.mode != RunMode.MULTIRUN:
        sys.exit(1)  # a single failed run is an error for the shell; a sweep goes on
    return summary
