"""The rerun recording of a job (``recording.rrd``, rerun-sdk 0.41), built in memory, written atomically.

Timeline ``sim_time``: the best flight in 3-D (obstacles, quadrotor pose, cable, link masses,
payload, leader and its path, target) and its time series; timeline ``iteration``: the optimiser
(gbest, mean fitness, w, c1, c2, diversity, the swarm in gain space). Written with
``rr.send_columns`` (one call per entity, no per-step logging) with a default blueprint.
Entities: docs/pipeline.md.
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..sim.obstacles import CYLINDER
from .jobfiles import atomic_path

FLUSH_TIMEOUT_S = 120.0  # encoding in memory takes well under a second per job; this only guards a stall

def _quaternions(R: np.ndarray) -> np.ndarray:
    """(T, 3, 3) body-to-world rotations -> (T, 4) unit quaternions [x, y, z, w] (rerun's order)."""
    return Rotation.from_matrix(np.asarray(R, dtype=np.float64)).as_quat()


def _colormap(values: np.ndarray) -> np.ndarray:
    """Values -> RGB uint8 on matplotlib's viridis (low = dark), NaN as the lowest colour."""
    from matplotlib import colormaps

    v = np.asarray(values, dtype=np.float64)
    lo, hi = np.nanmin(v), np.nanmax(v)
    u = np.zeros_like(v) if not hi > lo else np.clip(np.nan_to_num((v - lo) / (hi - lo)), 0.0, 1.0)
    return (colormaps["viridis"](u)[:, :3] * 255).round().astype(np.uint8)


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
        # built in memory, written by us: a file sink (rec.save) can hang in flush on a full disk
        stream = rec.binary_stream()
        rec.set_sinks(stream, default_blueprint=blueprint())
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
        write_stream(rec, stream, tmp, path)


def write_stream(rec, stream, tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Encode ``rec``'s in-memory ``stream`` (a bounded wait) and write the bytes to ``tmp``; disconnects ``rec``.

    Recordings are built in memory and written by us because a file sink (``rec.save``) can hang in
    flush on a full disk; here a full disk raises OSError (ENOSPC) at once."""
    try:
        data = stream.read(flush=True, flush_timeout_sec=FLUSH_TIMEOUT_S)
    except Exception as exc:  # noqa: BLE001 (rerun raises its own types)
        raise RuntimeError(f"{path}: rerun did not encode the recording within {FLUSH_TIMEOUT_S} s: {exc}") from exc
    finally:
        rec.disconnect()
    with open(tmp, "wb") as f:
        f.write(data or b"")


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
