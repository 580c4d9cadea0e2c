"""The job-directory contract: the file names, ``summary.json`` as :class:`JobSummary`, and the one job finder.

A job directory holds (docs/pipeline.md, Output schemas)::

    summary.json  trajectory.parquet  convergence.parquet  particles.parquet  obstacles.parquet
    recording.rrd (when job.record)  .hydra/config.yaml (+ hydra.yaml, overrides.yaml)  manifest.json  .lock

``manifest.json`` is written last (pipeline/jobfiles.py: ``write_manifest``) and lists the size and SHA-256 of
``summary.json``, every output and, from manifest version 2 on, ``.hydra/config.yaml``.

Every reader (resume, console summary, runs table, evaluation, viewer, reports, studies) finds jobs with
:func:`iter_jobs` and reads summaries as :class:`JobSummary`, so a job is complete, incomplete, failed or damaged
by one rule (:class:`JobRecord`). Light on purpose (standard library only; pyarrow is imported when a complete
job's ``convergence.parquet`` is cross-checked): the CLI imports this before any job runs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any, Iterable, Iterator

from .locks import LOCK, holder

# --------------------------------------------------------------------------- file names

SUMMARY = "summary.json"
TRAJECTORY = "trajectory.parquet"
CONVERGENCE = "convergence.parquet"
PARTICLES = "particles.parquet"
OBSTACLES = "obstacles.parquet"
RECORDING = "recording.rrd"  # only when job.record
MANIFEST = "manifest.json"  # written last: the completion marker
HYDRA_DIR = ".hydra"
HYDRA_FILES = ("config.yaml", "hydra.yaml", "overrides.yaml")  # what Hydra (hooks.save_hydra_files) writes there
HYDRA_CONFIG = f"{HYDRA_DIR}/config.yaml"  # the job's composed config, in the manifest from version 2 on
LOG = "pso_payload.log"  # appended to on every launch: not in the manifest
FAILURES = "failed_jobs.jsonl"  # in the sweep directory: jobs whose own directory could not take their summary
BUSY = "busy_jobs.jsonl"  # in the sweep directory: jobs not run because another config's process held them
TMP_PREFIX = ".tmp-"  # ".tmp-<name>-<pid>": a file being written (jobfiles.atomic_path)
OUTPUTS = (TRAJECTORY, CONVERGENCE, PARTICLES, OBSTACLES)  # every job's outputs (+ RECORDING when job.record)
MANIFEST_VERSION = 2  # 1: without HYDRA_CONFIG
SUMMARY_VERSION = 2  # 1: no "version" key, J_ref / J_rel_error / reference_dt_s (see JobSummary)


def outputs(record: bool) -> tuple[str, ...]:
    """The output files of a job run with ``job.record = record``."""
    return OUTPUTS + ((RECORDING,) if record else ())


# --------------------------------------------------------------------------- summary.json


@dataclass
class JobSummary:
    """``summary.json`` of one job (version :data:`SUMMARY_VERSION`). None: unknown, not applicable or non-finite
    (JSON has no NaN). Written by pipeline/job.py with :meth:`to_dict`, read everywhere with :meth:`from_dict`."""

    # what ran
    variant: str | None = None  # optimiser (variant.name)
    seed: int | None = None  # optimiser seed
    layout: str | None = None  # layout family (layout.name)
    # the recorded re-flight of the best gains
    gains: dict[str, float] | None = None  # {k_mx, .., k_tz[, planner.tune's]}: the best gains found [gain units]
    gain_names: list[str] | None = None  # the gain vector's columns (sim/tuned.py); None: written before (the six)
    J: float | None = None  # cost of that flight on the first training scenario [m s^2 + barrier]
    status: str | None = None  # reached / timeout / collision / diverged / stuck / swing; failed; locked; busy
    settling_time_s: float | None = None  # last time the payload error exceeded sim.settle_radius [s]
    min_clearance_m: float | None = None  # smallest clearance to an obstacle [m]
    max_swing_rad: float | None = None  # largest cable angle from the vertical [rad]
    final_error_m: float | None = None  # payload distance to the target at the end [m]
    path_length_m: float | None = None  # payload path length [m]
    wall_time_s: float | None = None  # the job's wall time [s]
    fitness_time_s: float | None = None  # time in the fitness (flights) [s]
    optimiser_time_s: float | None = None  # the optimiser's own time [s]
    evaluations: int | None = None  # flights used by the optimiser
    particles: int | None = None  # budget.particles
    iterations: int | None = None  # budget.iterations
    tviw_schedule: str | None = None  # decreasing / printed for tviw, else None
    start: list[float] | None = None  # payload start [m]
    target: list[float] | None = None  # payload target [m]
    config_hash: str | None = None  # sha256 (16 hex) of the resolved config without job.* (config.config_hash)
    package_version: str | None = None
    git_commit: str | None = None  # provenance.source_commit(); None when unknown
    complete: bool = False  # True: a finished job (its manifest decides whether its files are intact)
    error: str | None = None  # "<Type>: <message>" of a failed (or locked / busy) job
    config: dict[str, Any] | None = None  # the resolved config without job.* and hydra.* (what config_hash hashes)
    best_fitness: float | None = None  # the optimiser's best objective = convergence.parquet's final gbest
    layout_seed: int | None = None  # seed of the obstacle draw
    n_obstacles: int | None = None
    max_tilt_rad: float | None = None  # largest vehicle tilt [rad]
    t_end_s: float | None = None  # end of the recorded flight [s]
    nan_count: int | None = None  # non-finite fitness values the optimiser saw
    optimise_time_s: float | None = None  # job start to the end of the optimiser [s]
    replay_time_s: float | None = None  # re-flight and assessment [s]
    parquet_time_s: float | None = None  # writing the four tables [s]
    recording_time_s: float | None = None  # writing recording.rrd [s]
    dt_s: float | None = None  # sim.dt [s]
    horizon_s: float | None = None  # the horizon of the recorded (first) training scenario [s] (sim.horizon_for)
    overrides: list[str] = field(default_factory=list)  # the job's Hydra overrides
    pruned_evaluations: int | None = None  # flights stopped early at the optimiser's bound
    cost: str | None = None  # cost.kind (safe / time)
    train_scenarios: int | None = None  # training scenarios the objective is taken over
    flight_steps: int | None = None  # integration steps flown by the optimiser's flights
    pruned_flight_steps: int | None = None  # steps saved by pruning
    journal_replayed: int | None = None  # iterations answered from the journal of a killed run (job.journal), not flown again
    collision_margin_m: float | None = None  # sim.collision_margin [m] (0 in version-1 jobs that lack it)
    optimiser_info: dict[str, Any] = field(default_factory=dict)  # the optimiser's own notes (restarts, ...)
    objective: float | None = None  # the tuned objective of the best gains over the training scenarios
    J_fine_step: float | None = None  # the same objective at dt = fine_step_s, no early stop (v1: J_ref)
    J_fine_step_rel_error: float | None = None  # |objective - J_fine_step| / J_fine_step [-] (v1: J_rel_error)
    fine_step_s: float | None = None  # the fine step, 1 ms [s] (v1: reference_dt_s)
    status_fine_step: str | None = None  # the status of the recorded flight flown again at fine_step_s, no early stop
    J_fine_plant: float | None = None  # the same, only the plant at fine_step_s (the integration's error)
    J_fine_plant_rel_error: float | None = None  # |objective - J_fine_plant| / J_fine_plant [-]
    status_fine_plant: str | None = None  # that flight's status
    J_time: float | None = None  # eq (24) part of J [m s^2]
    barrier_s: float | None = None  # barrier integral [s] (safe / delivery: J = J_time + weight x barrier (+ swing_cost))
    swing_cost: float | None = None  # delivery: swing_weight x b(peak swing) [m s^2]
    J_floor: float | None = None  # J_time of the ideal straight flight at the leader's limits [m s^2]
    floor_share: float | None = None  # J_floor / J_time [-]
    train_J: list[float] | None = None  # per training scenario (train_scenarios > 1)
    train_status: list[str] | None = None
    train_status_fine_step: list[str] | None = None  # per training scenario at fine_step_s (train_scenarios > 1)
    train_horizon_s: list[float] | None = None  # per training scenario [s] (train_scenarios > 1)
    train_seeds: list[int] | None = None
    # the coordinates the optimiser searched (optim.*, docs/model.md §13); gains and tables are in gain units anyway
    search_space: str | None = None  # log (log10 of the gain) | linear; None: written before issue 19 (linear)
    gain_lower: list[float] | None = None  # the gain box searched, per gain in gain_names order [gain units]
    gain_upper: list[float] | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # keys this version does not know (kept, written back)
    version: int = SUMMARY_VERSION  # the version it was read from (to_dict always writes SUMMARY_VERSION)

    @classmethod
    def from_dict(cls, d: Any) -> "JobSummary":
        """Read a ``summary.json`` object of any version (no ``version`` key = 1); ValueError says what is wrong."""
        if not isinstance(d, dict):
            raise ValueError(f"{SUMMARY} is not a JSON object (a {type(d).__name__})")
        d = dict(d)
        version = d.pop("version", 1)
        if version not in (1, SUMMARY_VERSION):
            raise ValueError(f"{SUMMARY}: version {version!r} is not one this code reads (1, {SUMMARY_VERSION})")
        if version == 1:
            d = {_V1_RENAMED.get(k, k): v for k, v in d.items()}
            if d.get("complete") is True and d.get("collision_margin_m") is None:
                d["collision_margin_m"] = 0.0  # written before sim.collision_margin existed: flown without one
        known = {f.name for f in dataclasses.fields(cls)} - {"extra", "version"}
        s = cls(**{k: v for k, v in d.items() if k in known}, extra={k: v for k, v in d.items() if k not in known},
                version=version)
        if not isinstance(s.complete, bool):
            raise ValueError(f"{SUMMARY}: 'complete' is {s.complete!r}, not true or false")
        if s.complete and not (isinstance(s.gains, dict) and all(_is_number(v) for v in s.gains.values())):
            raise ValueError(f"{SUMMARY}: complete, but 'gains' is not an object of numbers")
        return s

    def to_dict(self) -> dict[str, Any]:
        """The ``summary.json`` object (this version; non-finite numbers are written as null by jobfiles.write_json)."""
        out: dict[str, Any] = {"version": SUMMARY_VERSION}
        for f in dataclasses.fields(self):
            if f.name not in ("extra", "version"):
                out[f.name] = getattr(self, f.name)
        return {**out, **self.extra}


_V1_RENAMED = {"J_ref": "J_fine_step", "J_rel_error": "J_fine_step_rel_error", "reference_dt_s": "fine_step_s"}


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def read_summary(job_dir: str | os.PathLike) -> JobSummary:
    """``job_dir/summary.json`` as a JobSummary; OSError if unreadable, ValueError (naming the file) if not one."""
    try:
        d = json.loads((Path(job_dir) / SUMMARY).read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{SUMMARY}: not JSON ({exc})") from None
    return JobSummary.from_dict(d)


# --------------------------------------------------------------------------- manifest.json


def file_entry(path: str | os.PathLike) -> dict:
    """{"size": bytes, "sha256": hex digest} of one file."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
            size += len(block)
    return {"size": size, "sha256": h.hexdigest()}


def read_manifest(job_dir: str | os.PathLike) -> dict:
    """The manifest of ``job_dir``; ValueError (with the reason) if it is absent or malformed."""
    path = Path(job_dir) / MANIFEST
    if not path.is_file():
        raise ValueError(f"{MANIFEST}: missing (the job did not finish, or was written before manifests existed)")
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{MANIFEST}: unreadable ({type(exc).__name__}: {exc})") from None
    files = m.get("files") if isinstance(m, dict) else None
    if not isinstance(files, dict) or not all(isinstance(v, dict) for v in files.values()):
        raise ValueError(f"{MANIFEST}: not a manifest (needs an object 'files' of name -> size, sha256)")
    return m


def check_manifest(job_dir: str | os.PathLike, required: Iterable[str] = ()) -> list[str]:
    """Every problem with the files of ``job_dir`` against its manifest (empty list = intact).

    ``required``: names that must be listed (``summary.json`` always; from manifest version 2 on also
    ``.hydra/config.yaml`` when the job has one: every job run through Hydra)."""
    job_dir = Path(job_dir)
    try:
        m = read_manifest(job_dir)
    except ValueError as exc:
        return [str(exc)]
    files = m["files"]
    sealed_config = m.get("version", 1) >= 2 and (job_dir / HYDRA_CONFIG).is_file()
    needed = [SUMMARY, *required] + ([HYDRA_CONFIG] if sealed_config else [])
    problems = [f"{name}: not in the manifest" for name in dict.fromkeys(needed) if name not in files]
    for name, entry in sorted(files.items()):
        p = PurePosixPath(name)
        if not name or p.is_absolute() or any(part in ("", ".", "..") for part in p.parts):
            problems.append(f"{name!r}: not a path inside the job directory (manifest tampered with)")
            continue
        path = job_dir / p
        if not path.is_file():
            problems.append(f"{name}: missing")
            continue
        size = path.stat().st_size
        if size != entry.get("size"):
            problems.append(f"{name}: {size} bytes, the manifest says {entry.get('size')} (truncated or replaced)")
        elif file_entry(path)["sha256"] != entry.get("sha256"):
            problems.append(f"{name}: SHA-256 differs from the manifest (content changed)")
    return problems


def contradiction(job_dir: str | os.PathLike, s: JobSummary) -> str | None:
    """Why a complete summary contradicts the job's own ``convergence.parquet`` (final gbest), else None.

    The final global best must equal ``best_fitness`` and ``objective``, and ``J`` when one scenario is trained on."""
    import pyarrow.parquet as pq

    try:
        gbest = pq.read_table(Path(job_dir) / CONVERGENCE, columns=["gbest"]).column("gbest").to_pylist()
    except Exception as exc:  # noqa: BLE001 (pyarrow raises several types for a bad file)
        return f"{CONVERGENCE}: unreadable ({type(exc).__name__}: {exc})"
    final = gbest[-1] if gbest else None
    final = final if final is not None and math.isfinite(final) else None
    keys = ["best_fitness", "objective"] + (["J"] if (s.train_scenarios or 1) == 1 else [])
    for key in keys:
        value = getattr(s, key)
        if key != "J" and value is None and s.version == 1:
            continue  # older version-1 summaries lack it
        same = (value is None and final is None) or (
            _is_number(value) and final is not None and math.isclose(value, final, rel_tol=1e-9, abs_tol=0.0))
        if not same:
            return f"{SUMMARY}: {key} = {value!r} contradicts {CONVERGENCE} (final gbest {final!r})"
    return None


# --------------------------------------------------------------------------- the job finder

COMPLETE, FAILED, INCOMPLETE, DAMAGED = "complete", "failed", "incomplete", "damaged"


@dataclass(frozen=True)
class JobRecord:
    """One job directory as found by :func:`iter_jobs`.

    ``state``: ``complete`` (the summary says complete, the manifest matches every listed and required file,
    the summary agrees with convergence.parquet), ``failed`` (the job ran and failed: its summary, or its line
    in the sweep's failed_jobs.jsonl, says why), ``incomplete`` (no summary, or no manifest: killed, still
    running, or written before manifests existed), ``damaged`` (a file does not match the manifest, the summary
    is unreadable or contradicts the job's own files). ``reason``: why it is not complete (every problem,
    "; "-joined, each naming its file), None when complete. ``holder``: the live process holding the job's
    lock now ("pid N on host H, config X"), else None."""

    dir: Path
    root: Path
    state: str
    reason: str | None
    summary: JobSummary | None
    holder: str | None = None

    @property
    def name(self) -> str:
        """The directory relative to its root ("." for the root itself)."""
        return os.path.relpath(self.dir, self.root)

    @property
    def complete(self) -> bool:
        return self.state == COMPLETE


def read_job(job_dir: str | os.PathLike, root: str | os.PathLike | None = None,
             required: Iterable[str] = OUTPUTS) -> JobRecord:
    """The :class:`JobRecord` of one job directory (``root``: what :attr:`JobRecord.name` is relative to;
    ``required``: the outputs a complete job must have sealed in its manifest, :func:`outputs`)."""
    d = Path(job_dir).resolve()
    root = Path(root).resolve() if root is not None else d
    who = holder(d)
    if not (d / SUMMARY).is_file():
        rec = _recorded(d, FAILURES)
        if rec is not None:
            try:
                s = JobSummary.from_dict({k: v for k, v in rec.items() if k not in ("job", "job_dir")})
                return JobRecord(d, root, FAILED, s.error or f"recorded in {FAILURES}", s, who)
            except ValueError:
                pass
        return JobRecord(d, root, INCOMPLETE, f"no {SUMMARY} (interrupted or still running)", None, who)
    try:
        s = read_summary(d)
    except (OSError, ValueError) as exc:
        return JobRecord(d, root, DAMAGED, str(exc) if isinstance(exc, ValueError) else f"{SUMMARY}: {exc}", None, who)
    if not s.complete:
        return JobRecord(d, root, FAILED, s.error or f"status {s.status}, complete = false", s, who)
    problems = check_manifest(d, required)
    if not (d / MANIFEST).exists():
        return JobRecord(d, root, INCOMPLETE, "; ".join(problems), s, who)
    if not problems and (why := contradiction(d, s)):
        problems = [why]
    return JobRecord(d, root, DAMAGED if problems else COMPLETE, "; ".join(problems) or None, s, who)


def iter_jobs(roots: Iterable[str | os.PathLike]) -> Iterator[JobRecord]:
    """One :class:`JobRecord` per job directory under ``roots`` (sweep, run or job directories), sorted by path per
    root, each once. A job directory holds ``summary.json``, ``.hydra/`` or a job lock, or is named in its sweep's
    failed_jobs.jsonl; paths under a ``.tmp-*`` directory are skipped. FileNotFoundError names a missing root."""
    roots = [Path(r) for r in roots]
    for r in roots:
        if not r.is_dir():
            raise FileNotFoundError(f"no such directory: {r}")
    seen: set[Path] = set()
    for root in (r.resolve() for r in roots):
        found = {p.parent for pattern in (SUMMARY, HYDRA_DIR, LOCK) for p in root.rglob(pattern)
                 if p.name != HYDRA_DIR or p.is_dir()}
        for f in root.rglob(FAILURES):
            found |= {(f.parent / str(rec["job"])).resolve() for rec in _records(f) if rec.get("job")}
        for d in sorted(found):
            inside = d == root or root in d.parents
            if d in seen or not inside or any(part.startswith(TMP_PREFIX) for part in d.relative_to(root).parts):
                continue
            seen.add(d)
            yield read_job(d, root)


def _records(path: Path) -> list[dict]:
    """The JSON objects of a ``*.jsonl`` file (unreadable lines skipped)."""
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return []
    out = []
    for line in lines:
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if isinstance(rec, dict):
            out.append(rec)
    return out


def _recorded(job_dir: Path, name: str) -> dict | None:
    """The last record of ``job_dir`` in its sweep's ``name`` (failed_jobs.jsonl or busy_jobs.jsonl), else None."""
    found = None
    for rec in _records(job_dir.parent / name):
        if rec.get("job") == job_dir.name:
            found = rec
    return found


@dataclass(frozen=True)
class BusyRecord:
    """A line of the sweep's busy_jobs.jsonl: the job in ``job_dir`` (``job``: its name) was not run at ``time``
    [s since the epoch] because ``holder`` held its directory for another config; ``config_hash``: the job's."""

    job: str
    job_dir: str
    config_hash: str | None
    holder: str
    time: float


def recorded_busy(job_dir: str | os.PathLike) -> BusyRecord | None:
    """The last busy_jobs.jsonl record of ``job_dir``, else None."""
    rec = _recorded(Path(job_dir), BUSY)
    try:
        return BusyRecord(**rec) if rec is not None else None
    except TypeError:  # not a record this code wrote
        return None
