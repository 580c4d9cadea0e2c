"""The viewer's layouts of a job's recordings (rerun 0.41 blueprints) and the cameras that frame them.

rerun 0.41 has one active timeline per recording (``TimePanel(timeline=...)``; a view cannot pick its
own), so the flight and the optimiser are two recordings of two application ids, each with its own
blueprint and timeline (pipeline/recording.py writes both into ``recording.rrd``). The cameras are
computed from the recorded points (``framing``); ``scene_points`` reads those points back from a
file, so ``python -m pso_payload.view`` sends the same blueprints as the file carries.
"""

from __future__ import annotations

import os

import numpy as np

FLIGHT_APP = "pso_payload"  # application ids: one blueprint (and so one timeline) per application in rerun
OPTIMISER_APP = "pso_payload_optimiser"
FIELD_OF_VIEW_DEG = 50.0  # the smaller of the 3-D view's angles we frame for (rerun's camera is wider)
# the static entities whose points a view frames (read back from the file by scene_points)
FRAMED = {FLIGHT_APP: ("/world/start", "/world/target", "/world/paths/quadrotor", "/world/paths/payload",
                       "/world/paths/leader"),
          OPTIMISER_APP: ("/optimiser/swarm/history", "/optimiser/swarm/best")}
COLOURS = {"payload": (250, 160, 20), "quadrotor": (60, 120, 220), "leader": (200, 40, 200),
           "gbest": (220, 40, 40), "mean": (120, 120, 120), "iteration_best": (40, 160, 60),
           "x": (220, 60, 60), "y": (40, 160, 60), "z": (60, 60, 220)}


def framing(points, up, side=(1.0, 0.0, 0.0), elevation_deg: float = 40.0,
            fov_deg: float = FIELD_OF_VIEW_DEG) -> tuple[np.ndarray, np.ndarray]:
    """Camera (eye, look target) [m] that sees every one of ``points`` (M, 3), from outside their box.

    Looks at the centre c of the axis-aligned bounding box from the direction ``side`` (made
    horizontal, i.e. normal to ``up``) raised by ``elevation_deg`` towards ``up``, at the distance
    d = r / sin(fov / 2), r the box's half diagonal (at least 1): the sphere of radius r about c,
    which holds every point, just fits inside the cone of half angle fov / 2, and d > r puts the eye
    outside it.
    Non-finite points are ignored; ValueError when none is left."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.size == 0:
        raise ValueError("framing: no finite point to frame")
    up = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = (lo + hi) / 2.0
    r = max(float(np.linalg.norm(hi - lo)) / 2.0, 1.0)
    h = np.asarray(side, dtype=np.float64) - np.dot(side, up) * up
    h = h / np.linalg.norm(h) if np.linalg.norm(h) > 1e-9 else np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9
                                                                       else [0.0, 1.0, 0.0])
    h = h / np.linalg.norm(h)
    e = np.radians(elevation_deg)
    direction = np.cos(e) * h + np.sin(e) * up
    dist = r / np.sin(np.radians(fov_deg) / 2.0)
    return centre + dist * direction, centre


def flight_side(points) -> np.ndarray:
    """The horizontal direction we look at the flight from: across the start -> target line (z down:
    (dy, -dx), to the right of the direction of travel), a quarter turn back towards the start."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = p[1, :2] - p[0, :2]
    d = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else np.array([1.0, 0.0])
    across = np.array([d[1], -d[0]])
    v = across - 0.5 * d
    return np.array([v[0], v[1], 0.0])


def _legend_off():
    import rerun.blueprint as rrb

    return rrb.PlotLegend(visible=False)  # every title names its series and colours: no legend covers a curve


def flight_blueprint(points=None):
    """The flight's layout on ``sim_time``: the 3-D view (camera framing ``points``: start, target, then the
    flight's paths) beside four time series whose titles name their curves (no legend over them)."""
    import rerun.blueprint as rrb

    eye = {}
    if points is not None:
        pos, look = framing(points, up=(0.0, 0.0, -1.0), side=flight_side(points))
        eye = {"eye_controls": rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=pos, look_target=look,
                                                 eye_up=(0.0, 0.0, -1.0))}
    ts = lambda name, *contents: rrb.TimeSeriesView(origin="flight", contents=list(contents), name=name,  # noqa: E731
                                                    plot_legend=_legend_off())
    layout = rrb.Horizontal(
        rrb.Spatial3DView(origin="world", name="Flight (z down): payload orange, quadrotor blue, leader magenta",
                          **eye),
        rrb.Vertical(
            ts("|e| to target [m]: payload orange, quad blue", "$origin/errors/payload_norm",
               "$origin/errors/quadrotor_norm"),
            ts("Thrust [N] grey; torque [N m] x red y green z blue", "$origin/control/thrust",
               "$origin/control/torque"),
            ts("Swing angle of the cable [rad]", "$origin/swing/angle"),
            ts("Min clearance to obstacles [m]", "$origin/clearance/min"),
        ),
        column_shares=[3, 2], name="Flight (timeline sim_time)",
    )
    return rrb.Blueprint(layout, rrb.TimePanel(timeline="sim_time", state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"), collapse_panels=False)


def optimiser_blueprint(points=None):
    """The optimiser's layout on ``iteration``: log10 J, coefficients, diversity, and the swarm in log10(gain)
    coordinates (camera outside the cloud of ``points``, every particle of every iteration)."""
    import rerun.blueprint as rrb

    eye, axis = {}, {}
    if points is not None:
        z = np.asarray(points, dtype=np.float64).reshape(-1, 3)[:, 2]
        z = z[np.isfinite(z)]
        if z.size:  # every plotted log10 J lies in the cloud's: a margin keeps the best off the plot's edge
            pad = max(0.08 * float(z.max() - z.min()), 0.05)
            axis = {"axis_y": rrb.ScalarAxis(range=(float(z.min()) - pad, float(z.max()) + pad))}
        pos, look = framing(points, up=(0.0, 0.0, 1.0), side=(1.0, -1.0, 0.0), elevation_deg=25.0)
        eye = {"eye_controls": rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=pos, look_target=look,
                                                 eye_up=(0.0, 0.0, 1.0))}
    layout = rrb.Horizontal(
        rrb.Vertical(
            rrb.TimeSeriesView(origin="optimiser/log10_fitness", plot_legend=_legend_off(), **axis,
                               name="log10 J: global best red, mean grey, iteration best green"),
            rrb.TimeSeriesView(origin="optimiser/coefficients", plot_legend=_legend_off(),
                               name="w red, c1 green, c2 blue"),
            rrb.TimeSeriesView(origin="optimiser/diversity", plot_legend=_legend_off(),
                               name="Swarm diversity (search coordinates)"),
        ),
        rrb.Spatial3DView(origin="optimiser/swarm", name="Swarm: mean log10 k_m, mean log10 k_t, log10 J", **eye),
        name="Optimiser (timeline iteration)",
    )
    return rrb.Blueprint(layout, rrb.TimePanel(timeline="iteration", state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"), collapse_panels=False)


def blueprint_for(application_id: str, points=None):
    """The default blueprint of the recording of ``application_id`` (FLIGHT_APP or OPTIMISER_APP)."""
    makers = {FLIGHT_APP: flight_blueprint, OPTIMISER_APP: optimiser_blueprint}
    if application_id not in makers:
        raise ValueError(f"no blueprint for application id {application_id!r}; allowed: {sorted(makers)}")
    return makers[application_id](points)


def scene_points(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """{application id: the (M, 3) points its camera frames}, read from the static entities ``FRAMED`` of each
    recording in the .rrd at ``path`` (an application with none of them is left out)."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    out: dict[str, np.ndarray] = {}
    for store in reader.recordings():
        wanted = FRAMED.get(store.application_id, ())
        found: dict[str, np.ndarray] = {}
        for chunk in reader.stream(store=store).to_chunks():
            if not chunk.is_static or chunk.entity_path not in wanted:
                continue
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                if name.endswith(("Points3D:positions", "LineStrips3D:strips")):
                    col = batch.column(name)
                    while pa.types.is_list(col.type) or pa.types.is_large_list(col.type):  # rows, strips
                        col = col.flatten()
                    xyz = col.flatten().to_numpy(zero_copy_only=False)  # fixed_size_list<float>[3]
                    found[chunk.entity_path] = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        if found:  # in FRAMED's order: the flight's start and target first (flight_side reads them)
            out[store.application_id] = np.concatenate([found[e] for e in wanted if e in found], axis=0)
    return out
