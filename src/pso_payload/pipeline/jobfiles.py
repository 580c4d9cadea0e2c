"""Writing a job's files: atomic JSON and Parquet, the table schemas, the manifest (the recording: recording.py).

The names and the reading side of the contract are in jobdir.py. Every file is written to a
temporary name in the same directory (``.tmp-<name>-<pid>``) and moved into place with
``os.replace`` after an fsync, so a killed job never leaves a truncated file under a final name.
``summary.json`` comes after the outputs and ``manifest.json`` (:func:`write_manifest`: sizes and
SHA-256 of every file) last: the manifest is the completion marker.

Schemas (docs/pipeline.md): ``trajectory.parquet`` has the SI unit in every column name and
in the Arrow field and schema metadata; ``convergence.parquet``, ``particles.parquet`` and
``obstacles.parquet`` are plain tables. ``recording.rrd`` is written with ``rr.send_columns``
(one call per entity, no per-step logging) and carries a default blueprint.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..sim.obstacles import CYLINDER, Obstacles
from ..sim.gains import GAIN_NAMES
from .jobdir import MANIFEST, MANIFEST_VERSION, TMP_PREFIX, file_entry

FRAME = "x, y horizontal, z down (e3 = gravity); ground z = 0; altitude = -z"

# suffix -> unit, longest first (so _m_s wins over _s and _m)
_SUFFIX_UNITS = (("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_Nm", "N m"), ("_rad", "rad"), ("_N", "N"),
                 ("_m", "m"), ("_s", "s"))


def unit_of(column: str) -> str | None:
    """The SI unit encoded in a column name's suffix (``quad_vx_m_s`` -> ``m/s``), else None."""
    for suffix, unit in _SUFFIX_UNITS:
        if column.endswith(suffix):
            return unit
    return None


# --------------------------------------------------------------------------- atomic writes


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success fsync and ``os.replace`` it into place."""
    path = Path(path)
    tmp = path.with_name(f"{TMP_PREFIX}{path.name}-{os.getpid()}")
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def clean_tmp(directory: str | os.PathLike, names) -> list[Path]:
    """Remove leftover temporary files of ``names`` (``.tmp-<name>-<pid>``); returns what was removed.

    Call it only while holding the directory's job lock (locks.py): every writer of a job
    directory holds that lock, so a temporary file found then belongs to a writer that is gone.
    The pid in the name is not trusted (pid reuse, other hosts).
    """
    removed = []
    for name in names:
        for p in Path(directory).glob(f"{TMP_PREFIX}{name}-*"):
            with contextlib.suppress(OSError):
                p.unlink()
                removed.append(p)
    return removed


def append_line(path: str | os.PathLike, obj: dict) -> None:
    """Append one JSON line (a single O_APPEND write: concurrent writers do not interleave)."""
    data = (json.dumps(_json_safe(obj), allow_nan=False, sort_keys=True) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, data)
    finally:
        os.close(fd)


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_safe(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None  # JSON has no NaN/inf: null
    return obj


def write_json(path: str | os.PathLike, obj: dict) -> None:
    """Atomic, pretty JSON; non-finite floats become null."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(_json_safe(obj), indent=2, allow_nan=False) + "\n")


def write_manifest(out_dir: str | os.PathLike, names, config_hash: str | None) -> dict:
    """Hash ``names`` (paths relative to ``out_dir``) and write ``manifest.json`` atomically; returns it.

    Call it last: until it is in place the job is incomplete (jobdir.check_manifest reads it)."""
    out_dir = Path(out_dir)
    manifest = {"version": MANIFEST_VERSION, "config_hash": config_hash,
                "files": {name: file_entry(out_dir / name) for name in sorted(set(names))}}
    write_json(out_dir / MANIFEST, manifest)
    return manifest


def write_table(path: str | os.PathLike, table: pa.Table) -> None:
    """Atomic Parquet (zstd). Content depends on the data only (no timestamps)."""
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def read_table(path: str | os.PathLike):
    """Parquet -> pandas DataFrame."""
    return pq.read_table(path).to_pandas()


def read_units(path: str | os.PathLike) -> dict[str, str]:
    """Column -> unit from the Arrow field metadata of a Parquet file."""
    schema = pq.read_schema(path)
    return {f.name: f.metadata[b"unit"].decode() for f in schema if f.metadata and b"unit" in f.metadata}


def _table(columns: dict[str, np.ndarray], metadata: dict[str, Any] | None = None, units: bool = False) -> pa.Table:
    fields, arrays = [], []
    for name, values in columns.items():
        arr = pa.array(values)
        unit = unit_of(name) if units else None
        fields.append(pa.field(name, arr.type, metadata={"unit": unit} if unit else None))
        arrays.append(arr)
    meta = {k: (v if isinstance(v, str) else json.dumps(_json_safe(v), sort_keys=True))
            for k, v in (metadata or {}).items()}
    if units:
        meta["units"] = json.dumps({n: unit_of(n) for n in columns if unit_of(n)}, sort_keys=True)
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta or None))


def table(columns: dict[str, np.ndarray], metadata: dict[str, Any] | None = None, units: bool = False) -> pa.Table:
    """An Arrow table of ``columns`` with JSON metadata; ``units``: the SI unit of each column from its suffix."""
    return _table(columns, metadata, units)


# --------------------------------------------------------------------------- tables


def trajectory_columns(traj) -> dict[str, np.ndarray]:
    """One row per recorded step; SI unit as the column-name suffix."""
    cols: dict[str, np.ndarray] = {"t_s": traj.t}
    xyz = "xyz"
    for i, a in enumerate(xyz):
        cols[f"quad_{a}_m"] = traj.quad_pos[:, i]
    for i, a in enumerate(xyz):
        cols[f"quad_v{a}_m_s"] = traj.quad_vel[:, i]
    eul = traj.euler
    for i, a in enumerate(("roll", "pitch", "yaw")):
        cols[f"{a}_rad"] = eul[:, i]
    cols["roll_des_rad"] = traj.attitude_des[:, 0]
    cols["pitch_des_rad"] = traj.attitude_des[:, 1]
    for i, a in enumerate(xyz):
        cols[f"omega_{a}_rad_s"] = traj.omega_body[:, i]
    n = traj.link_pos.shape[1]
    for j in range(n):
        for i, a in enumerate(xyz):
            cols[f"link{j + 1}_{a}_m"] = traj.link_pos[:, j, i]
    for i, a in enumerate(xyz):
        cols[f"payload_{a}_m"] = traj.payload_pos[:, i]
    for i, a in enumerate(xyz):
        cols[f"leader_{a}_m"] = traj.leader_pos[:, i]
    for i, a in enumerate(xyz):
        cols[f"leader_v{a}_m_s"] = traj.leader_vel[:, i]
    cols["thrust_N"] = traj.thrust
    for i, a in enumerate(xyz):
        cols[f"torque_{a}_Nm"] = traj.torque[:, i]
    for name, err in (("payload_err", traj.payload_error), ("quad_err", traj.quad_error),
                      ("tracking_err", traj.tracking_error)):
        for i, a in enumerate(xyz):
            cols[f"{name}_{a}_m"] = err[:, i]
    cols["payload_err_norm_m"] = np.linalg.norm(traj.payload_error, axis=1)
    cols["swing_rad"] = traj.swing_angle
    cols["clearance_m"] = traj.clearance
    return {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in cols.items()}


def trajectory_table(traj, metadata: dict[str, Any] | None = None) -> pa.Table:
    meta = {"frame": FRAME, "target_m": traj.target.tolist(), "cable_length_m": float(traj.cable_length),
            "clearance_m": "running minimum clearance up to t", **(metadata or {})}
    return _table(trajectory_columns(traj), meta, units=True)


def convergence_table(result, variant: str, seed: int, layout: str) -> pa.Table:
    """One row per iteration of an OptimResult (optim/base.py conventions: row 0 = the initial population)."""
    k = len(result.gbest)
    cols = {
        "iteration": np.arange(k, dtype=np.int64),
        "gbest": result.gbest, "mean_fitness": result.mean_fitness, "best_fitness": result.best_fitness_iter,
        "pruned": np.asarray(result.pruned, dtype=np.int64), "w": result.w, "c1": result.c1, "c2": result.c2,
        "mean_abs_velocity": result.mean_abs_velocity, "diversity": result.diversity,
    }
    cols = {n: (np.asarray(v, dtype=np.float64) if n not in ("iteration", "pruned") else v) for n, v in cols.items()}
    cols["variant"] = np.array([variant] * k, dtype=object)
    cols["seed"] = np.full(k, seed, dtype=np.int64)
    cols["layout"] = np.array([layout] * k, dtype=object)
    return _table(cols)


def particles_table(result, names=GAIN_NAMES) -> pa.Table:
    """Every evaluated particle at every iteration: iteration, particle, one column per gain of ``names`` (the six,
    then planner.tune's: tuned.gain_names), fitness, pruned (True: the flight stopped once its running J passed the
    optimiser's bound; fitness is a lower bound)."""
    pos = np.asarray(result.positions, dtype=np.float64)  # (K, N, D)
    k, n, d = pos.shape
    cols: dict[str, np.ndarray] = {
        "iteration": np.repeat(np.arange(k, dtype=np.int64), n),
        "particle": np.tile(np.arange(n, dtype=np.int64), k),
    }
    for j, name in enumerate(tuple(names)[:d]):
        cols[name] = pos[:, :, j].reshape(-1)
    cols["fitness"] = np.asarray(result.fitness, dtype=np.float64).reshape(-1)
    cols["pruned"] = ~np.asarray(result.exact, dtype=bool).reshape(-1)
    return _table(cols)


def obstacles_table(obstacles: Obstacles, horizon: float, t_end: float | None = None) -> pa.Table:
    """One row per obstacle at t = 0; centre at t is (cx, cy) + (vx, vy) t."""
    k = obstacles.n
    cols = {
        "index": np.arange(k, dtype=np.int64),
        "kind": np.array(["cylinder" if int(v) == CYLINDER else "box" for v in obstacles.kind], dtype=object),
        "cx_m": obstacles.center[:, 0], "cy_m": obstacles.center[:, 1],
        "hx_m": obstacles.half[:, 0], "hy_m": obstacles.half[:, 1], "r_m": obstacles.radius,
        "z_lo_m": obstacles.z[:, 0], "z_hi_m": obstacles.z[:, 1],
        "vx_m_s": obstacles.velocity[:, 0], "vy_m_s": obstacles.velocity[:, 1],
        "moving": np.asarray(obstacles.moving, dtype=bool),
        "horizon_s": np.full(k, float(horizon)),
        "t_end_s": np.full(k, float(horizon if t_end is None else t_end)),
    }
    return _table({n: (np.asarray(v, np.float64) if n.endswith(("_m", "_m_s", "_s")) else v) for n, v in cols.items()},
                  {"frame": FRAME}, units=True)
