"""Job outputs: atomic writers and readers for JSON, Parquet and the rerun recording.

Every file is written to a temporary name in the same directory (``.tmp-<name>-<pid>``) and
moved into place with ``os.replace`` after an fsync, so a killed job never leaves a truncated
file under a final name. ``summary.json`` is written last: it is the completion marker.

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
import subprocess
import sys
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .obstacles import CYLINDER, Obstacles

TMP_PREFIX = ".tmp-"
SUMMARY = "summary.json"
TRAJECTORY = "trajectory.parquet"
CONVERGENCE = "convergence.parquet"
PARTICLES = "particles.parquet"
OBSTACLES = "obstacles.parquet"
RECORDING = "recording.rrd"
OUTPUTS = (TRAJECTORY, CONVERGENCE, PARTICLES, OBSTACLES)  # + RECORDING when job.record
GAIN_COLUMNS = ("k_mx", "k_my", "k_mz", "k_tx", "k_ty", "k_tz")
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


def clean_tmp(directory: str | os.PathLike) -> list[Path]:
    """Remove leftover temporary files of killed writers; returns what was removed."""
    removed = []
    for p in Path(directory).glob(f"{TMP_PREFIX}*"):
        with contextlib.suppress(OSError):
            p.unlink()
            removed.append(p)
    return removed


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


def read_json(path: str | os.PathLike) -> dict:
    return json.loads(Path(path).read_text())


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
    """One row per iteration of a PSOResult (pso.py conventions: row 0 = the initial swarm)."""
    k = len(result.gbest)
    cols = {
        "iteration": np.arange(k, dtype=np.int64),
        "gbest": result.gbest, "mean_fitness": result.mean_fitness, "best_fitness": result.best_fitness_iter,
        "w": result.w, "c1": result.c1, "c2": result.c2, "mean_abs_velocity": result.mean_abs_velocity,
        "diversity": result.diversity,
    }
    cols = {n: (np.asarray(v, dtype=np.float64) if n != "iteration" else v) for n, v in cols.items()}
    cols["variant"] = np.array([variant] * k, dtype=object)
    cols["seed"] = np.full(k, seed, dtype=np.int64)
    cols["layout"] = np.array([layout] * k, dtype=object)
    return _table(cols)


def particles_table(result) -> pa.Table:
    """Every evaluated particle at every iteration: iteration, particle, the six gains, fitness."""
    pos = np.asarray(result.positions, dtype=np.float64)  # (K, N, D)
    k, n, d = pos.shape
    cols: dict[str, np.ndarray] = {
        "iteration": np.repeat(np.arange(k, dtype=np.int64), n),
        "particle": np.tile(np.arange(n, dtype=np.int64), k),
    }
    for j, name in enumerate(GAIN_COLUMNS[:d]):
        cols[name] = pos[:, :, j].reshape(-1)
    cols["fitness"] = np.asarray(result.fitness, dtype=np.float64).reshape(-1)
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


# --------------------------------------------------------------------------- rerun recording


def _quaternions(R: np.ndarray) -> np.ndarray:
    """(T, 3, 3) body-to-world rotations -> (T, 4) unit quaternions [x, y, z, w] (Shepperd, vectorised)."""
    R = np.asarray(R, dtype=np.float64)
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    diag = np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2], tr], axis=1)
    k = np.argmax(diag, axis=1)  # the largest of 4 x^2, 4 y^2, 4 z^2, 4 w^2 (up to a common term)
    q = np.empty((R.shape[0], 4))
    for case in range(4):
        m = k == case
        if not m.any():
            continue
        r = R[m]
        if case == 3:
            w = np.sqrt(1.0 + tr[m]) * 2.0
            q[m] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / w, (r[:, 0, 2] - r[:, 2, 0]) / w,
                             (r[:, 1, 0] - r[:, 0, 1]) / w, 0.25 * w], axis=1)
        else:
            i, j, l = case, (case + 1) % 3, (case + 2) % 3
            s = np.sqrt(np.maximum(1.0 + r[:, i, i] - r[:, j, j] - r[:, l, l], 0.0)) * 2.0
            out = np.empty((r.shape[0], 4))
            out[:, i] = 0.25 * s
            out[:, j] = (r[:, j, i] + r[:, i, j]) / s
            out[:, l] = (r[:, l, i] + r[:, i, l]) / s
            out[:, 3] = (r[:, l, j] - r[:, j, l]) / s
            q[m] = out
    return q / np.linalg.norm(q, axis=1, keepdims=True)


_VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], dtype=np.float64)


def _colormap(values: np.ndarray) -> np.ndarray:
    """Values -> RGB uint8 on a 5-stop viridis ramp (low = dark); no matplotlib import."""
    v = np.asarray(values, dtype=np.float64)
    lo, hi = np.nanmin(v), np.nanmax(v)
    u = np.zeros_like(v) if not hi > lo else np.clip((v - lo) / (hi - lo), 0.0, 1.0)
    x = u * (len(_VIRIDIS) - 1)
    i = np.minimum(x.astype(int), len(_VIRIDIS) - 2)
    f = (x - i)[:, None]
    return np.round(_VIRIDIS[i] * (1 - f) + _VIRIDIS[i + 1] * f).astype(np.uint8)


def blueprint():
    """Default layout: tab 1 the flight (3-D view + time series on sim_time), tab 2 the optimiser."""
    import rerun.blueprint as rrb

    flight = rrb.Horizontal(
        rrb.Spatial3DView(origin="world", name="Flight (z down)"),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="flight/errors", name="Payload / quadrotor error [m]"),
            rrb.TimeSeriesView(origin="flight/control", name="Thrust [N], torque [N m]"),
            rrb.TimeSeriesView(origin="flight/swing", name="Swing angle [rad]"),
            rrb.TimeSeriesView(origin="flight/clearance", name="Min clearance [m]"),
        ),
        column_shares=[3, 2], name="Flight (timeline sim_time)",
    )
    optimiser = rrb.Horizontal(
        rrb.Vertical(
            rrb.TimeSeriesView(origin="optimiser/fitness", name="Fitness J: gbest, mean, iteration best"),
            rrb.TimeSeriesView(origin="optimiser/coefficients", name="w, c1, c2"),
            rrb.TimeSeriesView(origin="optimiser/diversity", name="Swarm diversity"),
        ),
        rrb.Spatial3DView(origin="optimiser/swarm", name="Swarm: (mean k_m, mean k_t, log10 J)"),
        name="Optimiser (timeline iteration)",
    )
    return rrb.Blueprint(rrb.Tabs(flight, optimiser), rrb.TimePanel(timeline="sim_time"), collapse_panels=False)


def write_recording(path: str | os.PathLike, scenario, traj, result, *, payload_radius: float = 0.05,
                    body_radius: float = 0.25, application_id: str = "pso_payload", recording_id: str | None = None,
                    title: str | None = None) -> None:
    """Write ``recording.rrd`` atomically: the best flight on ``sim_time``, the optimiser on ``iteration``.

    Obstacles: static ones once (Boxes3D / Cylinders3D, solid), moving ones as centres over
    ``sim_time`` (sizes static), plus their initial outline. Quadrotor: Transform3D over time with a
    static body box and axis arrows; cable: LineStrips3D quadrotor -> link 1 -> ... -> payload;
    link masses and payload: Points3D; leader point over time and full paths as static strips.
    """
    import rerun as rr

    t = np.asarray(traj.t, dtype=np.float64)
    T = t.size
    n = traj.link_pos.shape[1]
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(application_id, recording_id=recording_id or "pso_payload", send_properties=False)
        rec.save(tmp, default_blueprint=blueprint())
        if title:
            rec.send_recording_name(title)
        tc = rr.TimeColumn("sim_time", duration=t)

        # ---- world, start, target
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        rec.log("world/target", rr.Points3D([scenario.target], radii=0.3, colors=[(40, 200, 40)], labels=["target"]),
                static=True)
        rec.log("world/start", rr.Points3D([scenario.start], radii=0.2, colors=[(200, 200, 200)], labels=["start"]),
                static=True)

        # ---- obstacles
        ob = scenario.obstacles
        zc = ob.z.mean(axis=1)
        zh = (ob.z[:, 1] - ob.z[:, 0]) / 2.0
        mov = np.asarray(ob.moving, dtype=bool)
        cyl = ob.kind == CYLINDER
        for moving, label in ((False, "static"), (True, "moving")):
            color = (236, 112, 190, 140) if moving else (150, 150, 150, 160)
            for is_cyl, shape in ((False, "boxes"), (True, "cylinders")):
                sel = np.flatnonzero((mov == moving) & (cyl == is_cyl))
                if sel.size == 0:
                    continue
                ent = f"world/obstacles/{label}/{shape}"
                c0 = np.column_stack([ob.center[sel], zc[sel]])
                if is_cyl:
                    arch = rr.Cylinders3D(radii=ob.radius[sel], lengths=2 * zh[sel], colors=[color] * sel.size,
                                          fill_mode="Solid", **({} if moving else {"centers": c0}))
                else:
                    arch = rr.Boxes3D(half_sizes=np.column_stack([ob.half[sel], zh[sel]]), colors=[color] * sel.size,
                                      fill_mode="Solid", **({} if moving else {"centers": c0}))
                rec.log(ent, arch, static=True)
                if moving:
                    centers = ob.center[sel][None, :, :] + ob.velocity[sel][None, :, :] * t[:, None, None]
                    c3 = np.concatenate([centers, np.broadcast_to(zc[sel][None, :, None], (T, sel.size, 1))], axis=2)
                    cols = (rr.Cylinders3D if is_cyl else rr.Boxes3D).columns(centers=c3.reshape(-1, 3))
                    rec.send_columns(ent, indexes=[tc], columns=cols.partition(np.full(T, sel.size)))
                    init = (rr.Cylinders3D(radii=ob.radius[sel], lengths=2 * zh[sel], centers=c0,
                                           colors=[(236, 112, 190)] * sel.size) if is_cyl else
                            rr.Boxes3D(half_sizes=np.column_stack([ob.half[sel], zh[sel]]), centers=c0,
                                       colors=[(236, 112, 190)] * sel.size))
                    rec.log(f"world/obstacles/moving_initial/{shape}", init, static=True)

        # ---- quadrotor pose, body and axes (in its own frame)
        rec.send_columns("world/quadrotor", indexes=[tc],
                         columns=rr.Transform3D.columns(translation=traj.quad_pos, quaternion=_quaternions(traj.R)))
        rec.log("world/quadrotor/body", rr.Boxes3D(half_sizes=[[body_radius, body_radius, 0.04]],
                                                   colors=[(60, 120, 220)], fill_mode="Solid"), static=True)
        rec.log("world/quadrotor/axes", rr.Arrows3D(vectors=[[0.5, 0, 0], [0, 0.5, 0], [0, 0, -0.5]],
                                                    colors=[(220, 60, 60), (60, 200, 60), (60, 60, 220)],
                                                    labels=["x body", "y body", "thrust"]), static=True)

        # ---- cable, link masses, payload, leader
        strips = np.concatenate([traj.quad_pos[:, None, :], traj.link_pos], axis=1)  # (T, n+1, 3)
        rec.send_columns("world/cable", indexes=[tc], columns=rr.LineStrips3D.columns(strips=list(strips)))
        rec.log("world/cable", rr.LineStrips3D.from_fields(radii=[0.015], colors=[(30, 30, 30)]), static=True)
        if n > 1:
            rec.send_columns("world/links", indexes=[tc], columns=rr.Points3D.columns(
                positions=traj.link_pos[:, :-1].reshape(-1, 3)).partition(np.full(T, n - 1)))
            rec.log("world/links", rr.Points3D.from_fields(radii=[0.04], colors=[(90, 90, 90)]), static=True)
        rec.send_columns("world/payload", indexes=[tc], columns=rr.Points3D.columns(positions=traj.payload_pos))
        rec.log("world/payload", rr.Points3D.from_fields(radii=[max(payload_radius, 0.05)], colors=[(250, 160, 20)]),
                static=True)
        rec.send_columns("world/leader", indexes=[tc], columns=rr.Points3D.columns(positions=traj.leader_pos))
        rec.log("world/leader", rr.Points3D.from_fields(radii=[0.12], colors=[(200, 40, 200)]), static=True)
        rec.log("world/paths/leader", rr.LineStrips3D([traj.leader_pos], colors=[(200, 40, 200)], radii=0.03),
                static=True)
        rec.log("world/paths/payload", rr.LineStrips3D([traj.payload_pos], colors=[(250, 160, 20)], radii=0.03),
                static=True)
        rec.log("world/paths/quadrotor", rr.LineStrips3D([traj.quad_pos], colors=[(60, 120, 220)], radii=0.02),
                static=True)

        # ---- flight time series
        def series(entity: str, values: np.ndarray, names: list[str]) -> None:
            v = np.asarray(values, dtype=np.float64)
            rec.send_columns(entity, indexes=[tc], columns=rr.Scalars.columns(scalars=v))
            rec.log(entity, rr.SeriesLines(names=names), static=True)

        series("flight/errors/payload", traj.payload_error, ["payload e_x", "payload e_y", "payload e_z"])
        series("flight/errors/payload_norm", np.linalg.norm(traj.payload_error, axis=1), ["|payload e|"])
        series("flight/errors/quadrotor", traj.quad_error, ["quad e_x", "quad e_y", "quad e_z"])
        series("flight/control/thrust", traj.thrust, ["thrust f"])
        series("flight/control/torque", traj.torque, ["tau_x", "tau_y", "tau_z"])
        series("flight/swing/angle", traj.swing_angle, ["swing"])
        series("flight/clearance/min", traj.clearance, ["min clearance"])

        # ---- optimiser on the iteration timeline
        k = len(result.gbest)
        it = np.arange(k, dtype=np.int64)

        def iseries(entity: str, values, name: str) -> None:
            v = np.asarray(values, dtype=np.float64)
            ok = np.isfinite(v)
            if not ok.any():
                return
            rec.send_columns(entity, indexes=[rr.TimeColumn("iteration", sequence=it[ok])],
                             columns=rr.Scalars.columns(scalars=v[ok]))
            rec.log(entity, rr.SeriesLines(names=[name]), static=True)

        iseries("optimiser/fitness/gbest", result.gbest, "gbest")
        iseries("optimiser/fitness/mean", result.mean_fitness, "mean fitness")
        iseries("optimiser/fitness/iteration_best", result.best_fitness_iter, "iteration best")
        iseries("optimiser/coefficients/w", result.w, "w")
        iseries("optimiser/coefficients/c1", result.c1, "c1")
        iseries("optimiser/coefficients/c2", result.c2, "c2")
        iseries("optimiser/diversity/diversity", result.diversity, "diversity")
        pos = np.asarray(result.positions, dtype=np.float64)  # (K, N, 6)
        fit = np.asarray(result.fitness, dtype=np.float64)
        finite = np.isfinite(fit) & (fit > 0)
        worst = np.log10(fit[finite].max()) if finite.any() else 0.0
        logj = np.where(finite, np.log10(np.where(finite, fit, 1.0)), worst)
        pts = np.stack([pos[:, :, :3].mean(axis=2), pos[:, :, 3:].mean(axis=2), logj], axis=2)  # (K, N, 3)
        npart = pts.shape[1]
        rec.send_columns("optimiser/swarm/particles", indexes=[rr.TimeColumn("iteration", sequence=it)],
                         columns=rr.Points3D.columns(positions=pts.reshape(-1, 3),
                                                     colors=_colormap(logj.reshape(-1))).partition(np.full(k, npart)))
        rec.log("optimiser/swarm/particles", rr.Points3D.from_fields(radii=[0.01]), static=True)
        best = np.asarray(result.best_position, dtype=np.float64)
        bj = np.log10(result.best_fitness) if np.isfinite(result.best_fitness) and result.best_fitness > 0 else worst
        rec.log("optimiser/swarm/best", rr.Points3D([[best[:3].mean(), best[3:].mean(), bj]], radii=0.02,
                                                    colors=[(255, 40, 40)], labels=["best"]), static=True)
        rec.flush()
        rec.disconnect()


def read_recording(path: str | os.PathLike) -> dict[str, Any]:
    """Summarise an .rrd with rerun's reader.

    Returns {"entities": {path: {"rows", "static_rows", "chunks", "timelines"}}, "recordings": n,
    "blueprints": n}; ``rows`` counts temporal rows (one per logged time), ``chunks`` shows that the
    data went in columnar (a handful of chunks per entity, not one per step).
    """
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    entities: dict[str, dict[str, Any]] = {}
    for chunk in reader.stream().to_chunks():
        e = entities.setdefault(chunk.entity_path, {"rows": 0, "static_rows": 0, "chunks": 0, "timelines": set()})
        e["chunks"] += 1
        if chunk.is_static:
            e["static_rows"] += chunk.num_rows
        else:
            e["rows"] += chunk.num_rows
            e["timelines"].update(chunk.timeline_names)
    for e in entities.values():
        e["timelines"] = sorted(e["timelines"])
    return {"entities": entities, "recordings": len(reader.recordings()), "blueprints": len(reader.blueprints())}


def verify_recording(path: str | os.PathLike, timeout: float = 120.0) -> tuple[bool, str]:
    """Run ``rerun rrd verify``; True only if it reports "1 file verified" (it exits 0 on empty files).

    ``python -m rerun`` of this interpreter, so the CLI is the installed rerun-sdk's version.
    """
    cmd = [sys.executable, "-m", "rerun", "rrd", "verify", str(path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    out = (proc.stdout or "") + (proc.stderr or "")
    return proc.returncode == 0 and "1 file verified" in out, out
