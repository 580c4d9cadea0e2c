"""The held-out flights of one job as one rerun recording (``heldout.rrd``, rerun-sdk 0.41).

One entity path per scenario, ``heldout/<scenario seed>/...``: its obstacles at t = 0 (static ones
solid, moving ones as outlines with their path), the payload's path (coloured by status: green
reached, orange timeout, red a failure), the quadrotor's path and the payload over ``sim_time``.
Scrub the timeline to see every flight at once; hide scenarios in the viewer's tree. Its own
application id (``HELDOUT_APP``: rerun keeps one blueprint per application), opening on ``sim_time``
with the camera framing every scenario's start, target and flown paths (recording_layout.framing).
"""

from __future__ import annotations

import os

import numpy as np

from ..sim.obstacles import CYLINDER
from .recording import write_stream
from .recording_layout import framing, flight_side
from .jobfiles import atomic_path

HELDOUT_APP = "pso_payload_heldout"

STATUS_COLOURS = {"reached": (40, 180, 60), "timeout": (240, 160, 20)}
FAILED_COLOUR = (220, 40, 40)


def write_heldout_recording(path: str | os.PathLike, scenarios, trajectories, statuses, title: str = "") -> None:
    """Write ``heldout.rrd`` atomically: one entity path per scenario (see the module docstring)."""
    import rerun as rr

    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(HELDOUT_APP, recording_id=f"heldout-{title}", send_properties=False)
        stream = rec.binary_stream()  # in memory: a file sink can hang on a full disk (recording.write_stream)
        rec.set_sinks(stream, default_blueprint=heldout_blueprint(scenarios, trajectories))
        if title:
            rec.send_recording_name(title)
        rec.log("heldout", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        for sc, tr, st in zip(scenarios, trajectories, statuses):
            base = f"heldout/{sc.seed}"
            ob = sc.obstacles
            zc, zh = ob.z.mean(axis=1), (ob.z[:, 1] - ob.z[:, 0]) / 2.0
            centres = np.column_stack([ob.center, zc])
            cyl = ob.kind == CYLINDER
            grey = (150, 150, 150, 90)
            if cyl.any():
                rec.log(f"{base}/obstacles/cylinders", rr.Cylinders3D(centers=centres[cyl], radii=ob.radius[cyl],
                                                                       lengths=2 * zh[cyl], colors=[grey] * int(cyl.sum())),
                        static=True)
            if (~cyl).any():
                rec.log(f"{base}/obstacles/boxes", rr.Boxes3D(centers=centres[~cyl], half_sizes=np.column_stack(
                    [ob.half[~cyl], zh[~cyl]]), colors=[grey] * int((~cyl).sum())), static=True)
            colour = STATUS_COLOURS.get(str(st), FAILED_COLOUR)
            rec.log(f"{base}/payload_path", rr.LineStrips3D([tr.payload_pos], colors=[colour], radii=0.03,
                                                             labels=[f"{sc.seed}: {st}"]), static=True)
            rec.log(f"{base}/quadrotor_path", rr.LineStrips3D([tr.quad_pos], colors=[(60, 120, 220)], radii=0.015),
                    static=True)
            rec.log(f"{base}/target", rr.Points3D([sc.target], radii=0.3, colors=[(40, 200, 40)]), static=True)
            tc = rr.TimeColumn("sim_time", duration=np.asarray(tr.t, dtype=np.float64))
            rec.send_columns(f"{base}/payload", indexes=[tc], columns=rr.Points3D.columns(positions=tr.payload_pos))
            rec.log(f"{base}/payload", rr.Points3D.from_fields(radii=[0.1], colors=[colour]), static=True)
        write_stream(rec, stream, tmp, path)


def heldout_blueprint(scenarios, trajectories):
    """One 3-D view on ``sim_time``, its camera framing every start, target and flown path (z down)."""
    import rerun.blueprint as rrb

    pts = [np.asarray(p, dtype=np.float64).reshape(-1, 3) for sc, tr in zip(scenarios, trajectories)
           for p in (sc.start, sc.target, tr.quad_pos, tr.payload_pos)]
    eye = {}
    if pts:
        allp = np.concatenate(pts, axis=0)
        pos, look = framing(allp, up=(0.0, 0.0, -1.0), side=flight_side(allp))
        eye = {"eye_controls": rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=pos, look_target=look,
                                                 eye_up=(0.0, 0.0, -1.0))}
    return rrb.Blueprint(rrb.Spatial3DView(origin="heldout", name="Held-out flights (z down)", **eye),
                         rrb.TimePanel(timeline="sim_time"), collapse_panels=False)
