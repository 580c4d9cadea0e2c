"""The rerun recordings of a job (``recording.rrd``, rerun-sdk 0.41), built in memory, written atomically.

rerun 0.41 has one active timeline per recording (a view cannot choose its own; the blueprint's
``TimePanel(timeline=...)`` sets it for the whole recording), so the file holds two recordings, each
with its own application id and default blueprint, and each opens on its own timeline:

* ``FLIGHT_APP``: the best flight on ``sim_time``: 3-D (obstacles, quadrotor pose, cable, link
  masses, payload, leader and its path, target), the camera framing start, target and the flight;
  time series (distances to the target, thrust, torque, swing, clearance);
* ``OPTIMISER_APP``: the optimiser on ``iteration``: log10 of the global best, mean and iteration
  best J, w, c1, c2, diversity, the swarm in log10(gain) coordinates framed from outside the cloud.

Written with ``rr.send_columns`` (one call per entity, no per-step logging). Entities: docs/pipeline.md.
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Any

import numpy as np

from ..sim.obstacles import CYLINDER
from .jobfiles import atomic_path
from .recording_layout import COLOURS, FLIGHT_APP, OPTIMISER_APP, blueprint_for

FLUSH_TIMEOUT_S = 120.0  # encoding in memory takes well under a second per job; this only guards a stall


def _quaternions(R: np.ndarray) -> np.ndarray:
    """(T, 3, 3) body-to-world rotations -> (T, 4) unit quaternions [x, y, z, w] (rerun's order)."""
    from scipy.spatial.transform import Rotation  # ~0.3 s import, only where a recording is written

    return Rotation.from_matrix(np.asarray(R, dtype=np.float64)).as_quat()


def _colormap(values: np.ndarray) -> np.ndarray:
    """Values -> RGB uint8 on matplotlib's viridis (low = dark), NaN as the lowest colour."""
    from matplotlib import colormaps

    v = np.asarray(values, dtype=np.float64)
    lo, hi = np.nanmin(v), np.nanmax(v)
    u = np.zeros_like(v) if not hi > lo else np.clip(np.nan_to_num((v - lo) / (hi - lo)), 0.0, 1.0)
    return (colormaps["viridis"](u)[:, :3] * 255).round().astype(np.uint8)


def write_recording(path: str | os.PathLike, scenario, traj, result, *, payload_radius: float = 0.05,
                    body_radius: float = 0.25, application_id: str = FLIGHT_APP, recording_id: str | None = None,
                    title: str | None = None) -> None:
    """Write ``recording.rrd`` atomically: two recordings (module docstring), the flight's then the optimiser's.

    Each is encoded in memory on its own stream with its own default blueprint; the file is the two
    encoded streams one after the other (an .rrd may hold several streams: rerun reads them all).
    The optimiser's recording id is ``<recording_id>/optimiser``."""
    import rerun as rr

    rid = recording_id or "pso_payload"
    flight = _flight_points(scenario, traj)
    with atomic_path(path) as tmp:
        data = b""
        for app, rec_id, name, log, framed in (
                (application_id, rid, title, lambda rec: _log_flight(rec, scenario, traj, payload_radius, body_radius),
                 flight),
                (OPTIMISER_APP, f"{rid}/optimiser", f"{title} (optimiser)" if title else None,
                 lambda rec: _log_optimiser(rec, result), _swarm_points(result))):
            rec = rr.RecordingStream(app, recording_id=rec_id, send_properties=False)
            # built in memory, written by us: a file sink (rec.save) can hang in flush on a full disk
            stream = rec.binary_stream()
            rec.set_sinks(stream, default_blueprint=blueprint_for(OPTIMISER_APP if app == OPTIMISER_APP else
                                                                  FLIGHT_APP, framed))
            if name:
                rec.send_recording_name(name)
            log(rec)
            data += encode_stream(rec, stream, path)
        merged = merge_streams(data, path)
        with open(tmp, "wb") as f:
            f.write(merged)


def merge_streams(data: bytes, path: str | os.PathLike, timeout: float = FLUSH_TIMEOUT_S) -> bytes:
    """Encoded .rrd streams one after the other -> one .rrd stream holding all their recordings and blueprints.

    rerun 0.41's file reader wants one stream per file (it checks the stream's footer), and a
    BinaryStream belongs to one recording; ``rerun rrd merge`` (the installed rerun-sdk's CLI, stdin to
    stdout, in memory) joins them, compacting chunks as it goes."""
    from .view import rerun_binary

    try:
        proc = subprocess.run([rerun_binary(), "rrd", "merge"], input=data, capture_output=True, timeout=timeout,
                              env={**os.environ, "RUST_LOG": "warn"})
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"{path}: rerun rrd merge did not finish within {timeout} s") from None
    if proc.returncode != 0 or not proc.stdout:
        raise RuntimeError(f"{path}: rerun rrd merge failed ({proc.returncode}): {proc.stderr.decode()[-500:]}")
    return proc.stdout


def _flight_points(scenario, traj) -> np.ndarray:
    """Start, target, then the quadrotor's, payload's and leader's paths [m] (M, 3): what the flight camera frames."""
    return np.concatenate([np.asarray(scenario.start, dtype=np.float64)[None], np.asarray(scenario.target,
                           dtype=np.float64)[None], traj.quad_pos, traj.payload_pos, traj.leader_pos], axis=0)


def _swarm_coordinates(result) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Particles as (mean log10 k_m, mean log10 k_t, log10 J): (K, N, 3), log10 J (K, N), the best point (3,), the
    worst finite log10 J (stands in for non-finite or non-positive J). Gains are in gain units (> 0); only the six
    gains k_mx .. k_tz are drawn (columns 0-5: tuned planner parameters, columns 6.., are not gains of the field)."""
    pos = np.log10(np.clip(np.asarray(result.positions, dtype=np.float64), 1e-300, None))  # (K, N, 6 + m)
    fit = np.asarray(result.fitness, dtype=np.float64)
    finite = np.isfinite(fit) & (fit > 0)
    worst = float(np.log10(fit[finite].max())) if finite.any() else 0.0
    logj = np.where(finite, np.log10(np.where(finite, fit, 1.0)), worst)
    pts = np.stack([pos[:, :, :3].mean(axis=2), pos[:, :, 3:6].mean(axis=2), logj], axis=2)
    b = np.log10(np.clip(np.asarray(result.best_position, dtype=np.float64), 1e-300, None))
    bj = float(np.log10(result.best_fitness)) if np.isfinite(result.best_fitness) and result.best_fitness > 0 else worst
    return pts, logj, np.array([b[:3].mean(), b[3:6].mean(), bj]), worst


def _swarm_points(result) -> np.ndarray:
    pts, _, best, _ = _swarm_coordinates(result)
    return np.concatenate([pts.reshape(-1, 3), best[None]], axis=0)


def _log_flight(rec, scenario, traj, payload_radius: float, body_radius: float) -> None:
    """The flight on ``sim_time``: obstacles (static solid, moving as centres over time plus their initial
    outline), quadrotor Transform3D with body and axes, cable, link masses, payload, leader, paths, series."""
    import rerun as rr

    t = np.asarray(traj.t, dtype=np.float64)
    T = t.size
    n = traj.link_pos.shape[1]
    tc = rr.TimeColumn("sim_time", duration=t)

    # ---- world, start, target
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    rec.log("world/target", rr.Points3D([scenario.target], radii=rr.Radius.ui_points(8.0), colors=[(40, 200, 40)],
                                         labels=["target"]),
            static=True)
    rec.log("world/start", rr.Points3D([scenario.start], radii=rr.Radius.ui_points(6.0), colors=[(200, 200, 200)],
                                        labels=["start"]),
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
                                               colors=[COLOURS["quadrotor"]], fill_mode="Solid"), static=True)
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
    rec.log("world/payload", rr.Points3D.from_fields(radii=[max(payload_radius, 0.05)], colors=[COLOURS["payload"]]),
            static=True)
    rec.send_columns("world/leader", indexes=[tc], columns=rr.Points3D.columns(positions=traj.leader_pos))
    rec.log("world/leader", rr.Points3D.from_fields(radii=[0.12], colors=[COLOURS["leader"]]), static=True)
    # paths, start and target in screen points (visible at any zoom); the vehicle, cable and payload in metres
    for name, pos, radius in (("leader", traj.leader_pos, rr.Radius.ui_points(1.0)),
                              ("payload", traj.payload_pos, rr.Radius.ui_points(2.5)),
                              ("quadrotor", traj.quad_pos, rr.Radius.ui_points(1.5))):
        rec.log(f"world/paths/{name}", rr.LineStrips3D([pos], colors=[COLOURS[name]], radii=radius), static=True)

    # ---- flight time series (colours fixed: the view titles name them, no legend)
    def series(entity: str, values: np.ndarray, names: list[str], colours: list[tuple], width: float = 1.5) -> None:
        v = np.asarray(values, dtype=np.float64)
        rec.send_columns(entity, indexes=[tc], columns=rr.Scalars.columns(scalars=v))
        rec.log(entity, rr.SeriesLines(names=names, colors=colours, widths=[width] * len(names)), static=True)

    xyz = [COLOURS["x"], COLOURS["y"], COLOURS["z"]]
    series("flight/errors/payload", traj.payload_error, ["payload e_x", "payload e_y", "payload e_z"], xyz)
    series("flight/errors/payload_norm", np.linalg.norm(traj.payload_error, axis=1), ["|payload e|"],
           [COLOURS["payload"]], 4.0)  # wider than the quadrotor's, which it mostly lies under
    series("flight/errors/quadrotor", traj.quad_error, ["quad e_x", "quad e_y", "quad e_z"], xyz)
    series("flight/errors/quadrotor_norm", np.linalg.norm(traj.quad_error, axis=1), ["|quad e|"],
           [COLOURS["quadrotor"]])
    series("flight/control/thrust", traj.thrust, ["thrust f"], [(110, 110, 110)])
    series("flight/control/torque", traj.torque, ["tau_x", "tau_y", "tau_z"], xyz)
    series("flight/swing/angle", traj.swing_angle, ["swing"], [(30, 30, 30)])
    series("flight/clearance/min", traj.clearance, ["min clearance"], [(30, 30, 30)])


def _log_optimiser(rec, result) -> None:
    """The optimiser on ``iteration``: J as recorded and its log10 (the plotted one), w, c1, c2, diversity, and the
    swarm: every particle of every iteration as a static faint history, the current iteration's coloured by log10 J,
    the best point, and labelled axes from the cloud's low corner (mean log10 k_m, mean log10 k_t, log10 J)."""
    import rerun as rr

    k = len(result.gbest)
    it = np.arange(k, dtype=np.int64)
    rec.log("optimiser/swarm", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def iseries(entity: str, values, name: str, colour=None, width: float | None = None) -> None:
        v = np.asarray(values, dtype=np.float64)
        ok = np.isfinite(v)
        if not ok.any():
            return
        rec.send_columns(entity, indexes=[rr.TimeColumn("iteration", sequence=it[ok])],
                         columns=rr.Scalars.columns(scalars=v[ok]))
        style = {**({"colors": [colour]} if colour else {}), **({"widths": [width]} if width else {})}
        rec.log(entity, rr.SeriesLines(names=[name], **style), static=True)

    def log10(values) -> np.ndarray:
        v = np.asarray(values, dtype=np.float64)
        return np.where(np.isfinite(v) & (v > 0), np.log10(np.where(v > 0, v, 1.0)), np.nan)

    for key, values, name in (("gbest", result.gbest, "gbest"), ("mean", result.mean_fitness, "mean fitness"),
                              ("iteration_best", result.best_fitness_iter, "iteration best")):
        iseries(f"optimiser/fitness/{key}", values, name)
        iseries(f"optimiser/log10_fitness/{key}", log10(values), f"log10 {name} J", COLOURS[key], 2.5)
    iseries("optimiser/coefficients/w", result.w, "w", COLOURS["x"])
    iseries("optimiser/coefficients/c1", result.c1, "c1", COLOURS["y"])
    iseries("optimiser/coefficients/c2", result.c2, "c2", COLOURS["z"])
    iseries("optimiser/diversity/diversity", result.diversity, "diversity")
    pts, logj, best, _ = _swarm_coordinates(result)
    npart = pts.shape[1]
    rec.send_columns("optimiser/swarm/particles", indexes=[rr.TimeColumn("iteration", sequence=it)],
                     columns=rr.Points3D.columns(positions=pts.reshape(-1, 3),
                                                 colors=_colormap(logj.reshape(-1))).partition(np.full(k, npart)))
    cloud = np.concatenate([pts.reshape(-1, 3), best[None]], axis=0)
    r = max(float(np.linalg.norm(np.ptp(cloud, axis=0))), 1e-3)
    rec.log("optimiser/swarm/particles", rr.Points3D.from_fields(radii=[0.012 * r]), static=True)
    rec.log("optimiser/swarm/history", rr.Points3D(pts.reshape(-1, 3), radii=0.004 * r, colors=[(170, 170, 170, 120)]),
            static=True)
    rec.log("optimiser/swarm/best", rr.Points3D([best], radii=0.02 * r, colors=[COLOURS["gbest"]], labels=["best"]),
            static=True)
    lo, span = cloud.min(axis=0), np.maximum(np.ptp(cloud, axis=0), 1e-3)
    rec.log("optimiser/swarm/axes", rr.Arrows3D(origins=[lo] * 3, vectors=np.diag(span * 1.05),
                                                colors=[COLOURS["x"], COLOURS["y"], COLOURS["z"]],
                                                labels=["mean log10 k_m", "mean log10 k_t", "log10 J"]), static=True)


def encode_stream(rec, stream, path: str | os.PathLike) -> bytes:
    """Encode ``rec``'s in-memory ``stream`` (a bounded wait) and return the bytes; disconnects ``rec``."""
    try:
        data = stream.read(flush=True, flush_timeout_sec=FLUSH_TIMEOUT_S)
    except Exception as exc:  # noqa: BLE001 (rerun raises its own types)
        raise RuntimeError(f"{path}: rerun did not encode the recording within {FLUSH_TIMEOUT_S} s: {exc}") from exc
    finally:
        rec.disconnect()
    return data or b""


def write_stream(rec, stream, tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Encode ``rec``'s in-memory ``stream`` (a bounded wait) and write the bytes to ``tmp``; disconnects ``rec``.

    Recordings are built in memory and written by us because a file sink (``rec.save``) can hang in
    flush on a full disk; here a full disk raises OSError (ENOSPC) at once."""
    data = encode_stream(rec, stream, path)
    with open(tmp, "wb") as f:
        f.write(data)


def read_recording(path: str | os.PathLike) -> dict[str, Any]:
    """Summarise an .rrd with rerun's reader.

    Every recording of the file (the flight's and the optimiser's, module docstring) in one entity map.
    Returns {"entities": {path: {"rows", "static_rows", "chunks", "timelines"}}, "recordings": n,
    "blueprints": n}; ``rows`` counts temporal rows (one per logged time), ``chunks`` shows that the
    data went in columnar (a handful of chunks per entity, not one per step).
    """
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    entities: dict[str, dict[str, Any]] = {}
    chunks = (c for store in reader.recordings() for c in reader.stream(store=store).to_chunks())
    for chunk in chunks:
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
