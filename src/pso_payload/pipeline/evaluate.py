"""Held-out evaluation stage: ``python -m pso_payload.evaluate SWEEP_DIR ... [--scenarios M] [--record]``.

For every complete job under the given directories (jobdir.iter_jobs; checked again under the job's lock:
its manifest seals ``.hydra/config.yaml``, and that config must have the summary's config hash): rebuild
its configuration (``.hydra/config.yaml``),
draw the M held-out scenarios of its layout family (sim/scenario_draws.py: seeds HELD_OUT_BASE + m,
never used for training; distribution ``family`` with the job's noise settings, or as given) and fly
its best gains on all of them in one parallel kernel call, next to the references: the hand-set
gains (:data:`HAND_SET`, docs/model.md) and the paper's printed SAPSO gains; then every one of
these flights again at dt = 1 ms without early stop (sim.assess.fine_step_setup), and once more with
only the plant at 1 ms, the controllers and the leader still at the job's dt (sim.assess.fine_plant_setup:
the integration's share of a change, docs/model.md §10). Writes into the
job directory, atomically: ``evaluation.parquet`` (one row per scenario and gain vector: scenario
seed, who, J, status, min clearance, settling time, max swing, final error, end time, the
scenario's horizon, ``J_fine_step`` / ``status_fine_step`` of the 1 ms flight and ``J_fine_plant`` /
``status_fine_plant`` of the plant-only one) and
``evaluation.json`` (the statistics of :func:`statistics` per gain vector, on the **1 ms status**,
the settings, the table's SHA-256, the commit of the code that evaluated, ``evaluation_commit``). With
``--record``, ``heldout.rrd``: the job's held-out flights, one entity path per scenario.

The files are written as one unit (:func:`write_unit`): all of them into a staging directory in the job
(``.tmp-evaluation-<pid>/``, each fsynced) first, then moved into place, ``heldout.rrd`` and the table before
``evaluation.json``, which holds the SHA-256 of both and so says which table and recording are its own. A
failed write (a full disk) leaves the previous evaluation as it was and is one line naming the file; a
reader (report/generalise) that finds a table or recording other than the one ``evaluation.json``
describes treats the job as not evaluated, never mixes two evaluations. The staging directory and
temporary files of a killed evaluation are removed by the next one (under the job lock).

Resume: a job whose ``evaluation.json`` matches it (same config hash and tuned gains as its
summary.json, same M and distribution, ``evaluation.parquet`` with the recorded SHA-256, and
``heldout.rrd`` with the recorded SHA-256 if asked for) is skipped (:func:`is_current`); ``--force`` re-evaluates it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from . import jobfiles as jf
from .jobdir import DAMAGED, HYDRA_CONFIG, TMP_PREFIX, JobSummary, iter_jobs, read_job
from .locks import JobLock, LockHeld
from .provenance import source_commit

EVALUATION = "evaluation.parquet"
EVALUATION_SUMMARY = "evaluation.json"
HELDOUT_RECORDING = "heldout.rrd"
STAGE = f"{TMP_PREFIX}evaluation-"  # + pid: the staging directory of one evaluation (write_unit)
# equal gains, the best of a coarse grid (pipelines/handset_grid.py; docs/model.md): fewest failures
HAND_SET = (0.6, 0.6, 0.6, 0.05, 0.05, 0.05)
PAPER_SAPSO = (0.0649, 0.0646, 0.065, 0.0122, 0.0121, 0.0123)  # §IV, SAPSO
Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n (95 % by default); (nan, nan) for n = 0."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # the exact interval contains k / n; keep it so against round-off at k = 0 and k = n
    return (0.0 if k == 0 else min(lo, p)), (1.0 if k == n else max(hi, p))


def statistics(J, status, clearance=None, status_production=None) -> dict:
    """Held-out statistics of one gain vector: median and IQR of J, collision probability and success rate
    (reached: at the target, no failure; = the delivery rate) with 95 % Wilson intervals, on ``status``
    (the evaluation passes the 1 ms status); with ``status_production`` also its counts and how many differ."""
    J = np.asarray(J, dtype=np.float64)
    status = np.asarray(status).astype(str)
    n = int(J.size)
    coll = int(np.sum(status == "collision"))
    ok = int(np.sum(status == "reached"))
    q25, q50, q75 = (np.percentile(J, [25, 50, 75]) if n else (math.nan,) * 3)
    out = {"n": n, "J_median": float(q50), "J_q25": float(q25), "J_q75": float(q75),
           "collision_probability": coll / n if n else math.nan, "collision_ci95": list(wilson(coll, n)),
           "success_rate": ok / n if n else math.nan, "success_ci95": list(wilson(ok, n)),
           "statuses": {s: int(c) for s, c in zip(*np.unique(status, return_counts=True))}}
    out["delivery_rate"] = out["success_rate"]
    if clearance is not None and n:
        out["min_clearance_m_median"] = float(np.median(clearance))
    if status_production is not None:
        prod = np.asarray(status_production).astype(str)
        out["statuses_production_dt"] = {s: int(c) for s, c in zip(*np.unique(prod, return_counts=True))}
        out["status_changed_at_fine_step"] = int(np.sum(prod != status))
    return out


def job_spec(job: Path, summary: JobSummary):
    """The job's validated JobSpec, from its resolved Hydra config, which must have the summary's config hash."""
    from omegaconf import OmegaConf

    from .config import build, config_hash

    path = job / HYDRA_CONFIG
    if not path.is_file():
        raise FileNotFoundError(f"{job}: no {HYDRA_CONFIG} (the evaluation needs the job's resolved config)")
    cfg = OmegaConf.load(path)
    if (h := config_hash(cfg)) != summary.config_hash:
        raise ValueError(f"{job}: {HYDRA_CONFIG} has config hash {h}, the job ran {summary.config_hash} (altered)")
    return build(cfg)


def tuned_gains(job: Path, summary: JobSummary, spec) -> np.ndarray:
    """The job's best gains (D,) in its config's column order: the six, then the planner parameters it tuned
    (sim/tuned.py); ValueError if the summary's gain names differ from the config's. The box they were searched in
    is ``spec.space.gain_bounds``."""
    from ..sim.gains import GAIN_NAMES
    from ..sim.tuned import gain_names

    names = gain_names(spec.planner.tune)
    if tuple(summary.gain_names or GAIN_NAMES) != names:  # a job written before gain_names: the six
        raise ValueError(f"{job}: summary gain_names {summary.gain_names} differ from its config's {list(names)}")
    return np.array([summary.gains[g] for g in names], dtype=np.float64)


def is_current(job: Path, summary: JobSummary, m: int, distribution: str, record: bool) -> dict | None:
    """The job's evaluation.json if it matches the job and the request (module docstring), else None."""
    path = job / EVALUATION_SUMMARY
    if not path.is_file() or not (job / EVALUATION).is_file() or (record and not (job / HELDOUT_RECORDING).is_file()):
        return None
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(old, dict):
        return None
    same = (old.get("config_hash") is not None and old.get("config_hash") == summary.config_hash
            and old.get("tuned_gains") == summary.gains and old.get("held_out") == m
            and old.get("distribution") == distribution and (old.get("recorded") is True or not record))
    if not same or old.get("evaluation_sha256") != _sha256(job / EVALUATION):
        return None
    if record and old.get("heldout_sha256") != _sha256(job / HELDOUT_RECORDING):
        return None  # a recording of another evaluation (or one written before the SHA-256 was recorded)
    return old


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class NotWritten(OSError):
    """The evaluation's files could not be written (a full disk, a read-only directory); the previous ones stand."""


def clean_leftovers(job: Path) -> list[Path]:
    """Remove what a killed evaluation left in ``job`` (its staging directory, temporary files); only under the
    job lock (jobfiles.clean_tmp: every writer holds it, so what is found then belongs to a writer that is gone)."""
    removed = jf.clean_tmp(job, (EVALUATION, EVALUATION_SUMMARY, HELDOUT_RECORDING))
    for d in job.glob(f"{STAGE}*"):
        shutil.rmtree(d, ignore_errors=True)
        removed.append(d)
    return removed


def write_unit(job: Path, table, out: dict, recording=None) -> None:
    """Write ``evaluation.parquet``, ``heldout.rrd`` (``recording(path)`` writes it; None: no recording, an older
    one is removed) and ``evaluation.json`` (``out`` + the SHA-256 of the other two) as one unit (module docstring).

    :class:`NotWritten` (one line naming the file) if any cannot be written: then nothing in ``job`` changed."""
    stage = job / f"{STAGE}{os.getpid()}"
    shutil.rmtree(stage, ignore_errors=True)
    name = EVALUATION
    try:
        try:
            stage.mkdir()
            jf.write_table(stage / EVALUATION, table)  # each file fsynced (jobfiles.atomic_path)
            out["evaluation_sha256"] = _sha256(stage / EVALUATION)
            if recording is not None:
                name = HELDOUT_RECORDING
                recording(stage / HELDOUT_RECORDING)
                out["heldout_sha256"] = _sha256(stage / HELDOUT_RECORDING)
            name = EVALUATION_SUMMARY
            jf.write_json(stage / EVALUATION_SUMMARY, out)
        except OSError as exc:
            raise NotWritten(exc.errno, f"could not write {job / name}: {exc.strerror or exc}; the previous "
                                        "evaluation (if any) is unchanged") from exc
        # every file is complete: move them in, evaluation.json (which names the other two by SHA-256) last
        if recording is not None:
            os.replace(stage / HELDOUT_RECORDING, job / HELDOUT_RECORDING)
        else:
            (job / HELDOUT_RECORDING).unlink(missing_ok=True)  # an older one would not show these flights
        os.replace(stage / EVALUATION, job / EVALUATION)
        os.replace(stage / EVALUATION_SUMMARY, job / EVALUATION_SUMMARY)
        fd = os.open(job, os.O_RDONLY)
        try:
            os.fsync(fd)  # the renames themselves
        finally:
            os.close(fd)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def evaluate_job(job: Path, m: int | None = None, distribution: str = "family", record: bool = False,
                 force: bool = False) -> dict:
    """Fly the job's best gains and the references on its M held-out scenarios; write the job's evaluation files.

    Skipped (returns the stored evaluation with ``skipped: True``) when :func:`is_current`, unless ``force``.
    The job directory is locked meanwhile (locks.py): :class:`LockHeld` if a job or another evaluation holds it;
    ValueError if the job is not complete (jobdir.read_job) once locked."""
    with JobLock(job).acquire():  # LockHeld: a job or another evaluation runs in this directory now
        clean_leftovers(job)
        return _evaluate_locked(job, m, distribution, record, force)


def _evaluate_locked(job: Path, m: int | None, distribution: str, record: bool, force: bool) -> dict:
    import dataclasses

    from ..sim.assess import FINE_DT, fine_plant_setup, fine_step_setup
    from ..sim.closed_loop import simulate
    from ..sim.scenario_draws import held_out
    from ..sim.gains import GAIN_BOUNDS, GAIN_NAMES
    from ..sim.statuses import STATUS
    from ..sim.tuned import gain_names

    t0 = time.perf_counter()
    rec = read_job(job)
    if not rec.complete:
        raise ValueError(f"{job}: {rec.state}: {rec.reason}")
    summary = rec.summary
    spec = job_spec(job, summary)
    names = gain_names(spec.planner.tune)  # the six gains, then the tuned planner parameters (flown with them)
    gains = tuned_gains(job, summary, spec)
    cfg = dataclasses.replace(spec.scenario_config, distribution=distribution)
    m = int(m or cfg.held_out)
    if not force and (old := is_current(job, summary, m, distribution, record)) is not None:
        return {**old, "skipped": True}
    scenarios = held_out(spec.layout, cfg, spec.vehicle, m, spec.layout_seed, spec.layout_overrides)
    who = ("tuned", "hand_set", "paper_sapso")
    preset = [float(getattr(spec.planner, n)) for n in names[len(GAIN_NAMES):]]  # the references fly the preset's
    G = np.array([gains, [*HAND_SET, *preset], [*PAPER_SAPSO, *preset]], dtype=np.float64)
    lo, hi = spec.space.gain_bounds  # the tuned gains lie in the job's box, the references in the paper's
    n6 = len(GAIN_NAMES)
    box = (np.minimum(lo, np.concatenate([np.full(n6, GAIN_BOUNDS[0]), preset])),
           np.maximum(hi, np.concatenate([np.full(n6, GAIN_BOUNDS[1]), preset])))
    res = simulate(scenarios, G, setup=spec.setup(), record=[0] if record else (), gain_bounds=box)
    # the 1 ms status is the one counted
    fine = simulate(scenarios, G, setup=fine_step_setup(spec.setup()), gain_bounds=box)
    status = np.array([[STATUS[int(s)] for s in row] for row in np.atleast_2d(res.status)])
    status_fine = np.array([[STATUS[int(s)] for s in row] for row in np.atleast_2d(fine.status)])
    plant_setup = fine_plant_setup(spec.setup())  # the integration alone at 1 ms (not counted: it splits the error)
    plant = simulate(scenarios, G, setup=plant_setup, gain_bounds=box)
    status_plant = np.array([[STATUS[int(s)] for s in row] for row in np.atleast_2d(plant.status)])
    seeds = np.array([s.seed for s in scenarios], dtype=np.int64)
    cols = {"scenario_seed": np.repeat(seeds, len(who)), "gains": np.tile(np.array(who, dtype=object), m)}
    for name, unit in (("J", ""), ("min_clearance", "_m"), ("settling_time", "_s"), ("max_swing", "_rad"),
                       ("final_error", "_m"), ("t_end", "_s"), ("horizon", "_s")):
        cols[name + unit] = np.asarray(getattr(res, name), dtype=np.float64).reshape(-1)
    cols["status"] = status.reshape(-1).astype(object)
    cols["J_fine_step"] = np.asarray(fine.J, dtype=np.float64).reshape(-1)
    cols["status_fine_step"] = status_fine.reshape(-1).astype(object)
    cols["J_fine_plant"] = np.asarray(plant.J, dtype=np.float64).reshape(-1)
    cols["status_fine_plant"] = status_plant.reshape(-1).astype(object)
    table = jf.table(cols, {"job": str(job.name), "distribution": distribution}, units=True)
    out = {"job": str(job), "variant": summary.variant, "seed": summary.seed,
           "layout": summary.layout, "train_scenarios": summary.train_scenarios or 1,
           "scenario": dataclasses.asdict(spec.scenario_config), "distribution": distribution, "held_out": m,
           "held_out_seeds": [int(seeds[0]), int(seeds[-1])],
           "train_J": summary.objective if summary.objective is not None else summary.J,
           "config_hash": summary.config_hash, "tuned_gains": summary.gains, "fine_step_s": FINE_DT,
           "fine_plant_substeps": int(plant_setup.substeps),
           "evaluation_commit": source_commit(),  # the code that flew these flights (the job's own: summary.json)
           "horizon_s": [float(h) for h in np.atleast_2d(res.horizon)[:, 0]]}
    for i, w in enumerate(who):
        out[w] = statistics(res.J[:, i], status_fine[:, i], res.min_clearance[:, i], status[:, i])
        out[w]["status_changed_with_fine_plant"] = int(np.sum(status_plant[:, i] != status[:, i]))
    recording = None
    if record:
        from .heldout_recording import write_heldout_recording

        def write(path):
            write_heldout_recording(path, scenarios, [res.trajectories[(j, 0)] for j in range(m)],
                                    [status[j, 0] for j in range(m)], title=f"held-out flights of {job.name}")
        recording = write
    out["recorded"] = bool(record)
    out["wall_time_s"] = time.perf_counter() - t0
    write_unit(job, table, out, recording)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.evaluate", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep or job directories")
    ap.add_argument("--scenarios", type=int, default=None, help="M held-out scenarios (default: scenario.held_out)")
    ap.add_argument("--distribution", choices=("family", "fixed"), default="family",
                    help="family: new obstacle fields (default); fixed: the job's own field with new noise")
    ap.add_argument("--record", action="store_true", help="also write heldout.rrd per job")
    ap.add_argument("--force", action="store_true",
                    help="re-evaluate jobs whose evaluation.json already matches them (default: skip those)")
    a = ap.parse_args(argv)
    if a.scenarios is not None and not 1 <= a.scenarios <= 10_000:
        print(f"pso_payload.evaluate: --scenarios must be in [1, 10000], got {a.scenarios}", file=sys.stderr)
        return 2
    try:
        found = list(iter_jobs(a.dirs))
    except FileNotFoundError as exc:
        print(f"pso_payload.evaluate: {exc}", file=sys.stderr)
        return 2
    jobs = [rec.dir for rec in found if rec.complete]
    damaged = [rec for rec in found if rec.state == DAMAGED]
    for rec in damaged:
        print(f"evaluate {rec.dir}: not evaluated: damaged: {rec.reason}", file=sys.stderr)
    if not jobs:
        print(f"pso_payload.evaluate: no complete job under {', '.join(a.dirs)}", file=sys.stderr)
        return 1
    failed, skipped, busy = len(damaged), 0, 0
    for job in jobs:
        try:
            out = evaluate_job(job, a.scenarios, a.distribution, a.record, a.force)
        except LockHeld as exc:
            busy += 1
            print(f"evaluate {job}: not evaluated: {exc}; rerun after it ends", file=sys.stderr)
            continue
        except NotWritten as exc:  # a full disk: one line naming the file
            failed += 1
            print(f"evaluate {job}: failed: {exc.strerror}", file=sys.stderr)
            continue
        except Exception as exc:  # noqa: BLE001 (one bad job must not stop the others)
            failed += 1
            print(f"evaluate {job}: failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            continue
        if out.get("skipped"):
            skipped += 1
            print(f"evaluate {job}: skipped ({EVALUATION_SUMMARY} matches the job; --force re-evaluates)")
            continue
        t = out["tuned"]
        lo, hi = t["collision_ci95"]
        print(f"evaluate {job}: {out['held_out']} held-out scenarios, median J {t['J_median']:.1f}, collision "
              f"probability {t['collision_probability']:.2f} [{lo:.2f}, {hi:.2f}], success {t['success_rate']:.2f} "
              f"({out['wall_time_s']:.1f} s)")
    print(f"{len(jobs) + len(damaged) - failed - skipped - busy} of {len(jobs) + len(damaged)} job(s) evaluated"
          + (f", {skipped} skipped" if skipped else "") + (f", {busy} held by another process" if busy else "")
          + (f", {failed} failed or damaged" if failed else ""))
    return 1 if failed or busy else 0


if __name__ == "__main__":
    raise SystemExit(main())
