"""The recording's layout (issue 23.5): two recordings, each on its own timeline with its own blueprint; cameras
that see every framed point from outside their box; log10 J; the swarm in log10(gain) coordinates."""

from __future__ import annotations

import numpy as np
import pytest
from rerun.chunk import RrdReader

from pso_payload.optim.base import Budget
from pso_payload.optim.registry import optimise
from pso_payload.pipeline import recording as R
from pso_payload.pipeline import recording_layout as L
from pso_payload.pipeline.jobdir import RECORDING
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.sim_config import SimConfig

GAINS = np.array([[0.006, 0.046, 0.936, 0.229, 0.995, 0.652]])


def _cone_half_angles(eye, look, points):
    """Angle [deg] between the view axis (eye -> look) and eye -> each point."""
    axis = (look - eye) / np.linalg.norm(look - eye)
    rays = points - eye
    return np.degrees(np.arccos(np.clip(rays @ axis / np.linalg.norm(rays, axis=1), -1, 1)))


@pytest.mark.parametrize("seed", range(5))
def test_framing_sees_every_point_from_outside_their_box(seed):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(200, 3)) * rng.uniform(0.1, 50, size=3) + rng.uniform(-100, 100, size=3)
    up = np.array([0.0, 0.0, -1.0])
    eye, look = L.framing(pts, up=up, side=rng.normal(size=3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    np.testing.assert_allclose(look, (lo + hi) / 2)
    assert not np.all((eye >= lo) & (eye <= hi)), "the eye is inside the box it frames"
    assert _cone_half_angles(eye, look, pts).max() <= L.FIELD_OF_VIEW_DEG / 2 + 1e-9
    assert np.dot(eye - look, up) > 0  # from above (z down: up is -z)
    sharper = L.framing(pts, up=up, side=(1, 0, 0), fov_deg=20.0)[0]
    assert np.linalg.norm(sharper - look) > np.linalg.norm(L.framing(pts, up=up, side=(1, 0, 0))[0] - look)


def test_framing_rejects_no_finite_point_and_ignores_nan():
    with pytest.raises(ValueError, match="no finite point"):
        L.framing(np.full((3, 3), np.nan), up=(0, 0, 1))
    pts = np.array([[0, 0, 0], [10, 0, 0], [np.nan, 1e9, 0]])
    eye, look = L.framing(pts, up=(0, 0, 1))
    np.testing.assert_allclose(look, [5, 0, 0])
    with pytest.raises(ValueError, match="allowed"):
        L.blueprint_for("someone_else")


def test_flight_side_is_across_the_line_of_travel():
    side = L.flight_side(np.array([[0, 0, 0], [10, 0, -5.0]]))
    assert side[2] == 0 and side[1] < 0 and side[0] < 0  # to the right of +x (z down), a little behind the start


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    sc = make_layout("paper")
    traj = simulate(sc, GAINS, sim=SimConfig(dt=0.02, horizon=20.0), record=[0]).trajectories[0]

    def f(x):
        return np.sum((np.log10(x) + 1.5) ** 2, axis=1) * 1e5 + 10.0

    res = optimise("classic", f, np.array([[0.001, 1.0]] * 6), Budget(particles=6, iterations=5),
                   np.random.default_rng(1))
    path = tmp_path_factory.mktemp("rec") / RECORDING
    R.write_recording(path, sc, traj, res, recording_id="abc", title="t")
    return path, sc, traj, res


def test_two_recordings_each_on_its_own_timeline(written):
    path, *_ = written
    ok, out = R.verify_recording(path)
    assert ok, out
    reader = RrdReader(str(path))
    stores = {st.application_id: st for st in reader.recordings()}
    assert set(stores) == {L.FLIGHT_APP, L.OPTIMISER_APP}
    assert stores[L.OPTIMISER_APP].recording_id == "abc/optimiser" and stores[L.FLIGHT_APP].recording_id == "abc"
    assert sorted(b.application_id for b in reader.blueprints()) == sorted(stores)
    for app, timeline, prefix in ((L.FLIGHT_APP, "sim_time", ("/world", "/flight")),
                                  (L.OPTIMISER_APP, "iteration", ("/optimiser",))):
        names = set()
        for c in reader.stream(store=stores[app]).to_chunks():
            if c.entity_path == "/__properties":
                continue
            assert c.entity_path.startswith(prefix), (app, c.entity_path)
            names.update(c.timeline_names)
        assert names == {timeline}, (app, names)


def _static_values(path, app, entity, _suffix):
    reader = RrdReader(str(path))
    store = next(st for st in reader.recordings() if st.application_id == app)
    return reader.stream(store=store).collect().reader("iteration", contents=entity).to_pandas()


def test_fitness_is_plotted_as_log10(written):
    path, _, _, res = written
    df = _static_values(path, L.OPTIMISER_APP, "/optimiser/log10_fitness/**", "")
    col = next(c for c in df.columns if c.startswith("/optimiser/log10_fitness/gbest") and c.endswith("scalars"))
    got = np.array([np.asarray(v)[0] for v in df[col]], dtype=np.float64)
    np.testing.assert_allclose(got, np.log10(res.gbest), rtol=0, atol=1e-9)
    mean = next(c for c in df.columns if c.startswith("/optimiser/log10_fitness/mean") and c.endswith("scalars"))
    m = np.array([np.asarray(v)[0] for v in df[mean]], dtype=np.float64)
    np.testing.assert_allclose(m, np.log10(res.mean_fitness), rtol=0, atol=1e-9)


def test_swarm_in_log10_gain_coordinates_framed_from_outside(written):
    path, _, _, res = written
    pts = L.scene_points(path)
    cloud = pts[L.OPTIMISER_APP]
    pos = np.asarray(res.positions)  # (K, N, 6), gains
    want = np.stack([np.log10(pos[:, :, :3]).mean(axis=2), np.log10(pos[:, :, 3:]).mean(axis=2),
                     np.log10(res.fitness)], axis=2).reshape(-1, 3)
    np.testing.assert_allclose(cloud[:-1], want, rtol=0, atol=1e-5)  # float32 in the file; then the best point
    assert (cloud[:, :2] <= 0).all() and (cloud[:, :2] >= -3 - 1e-6).all()  # log10 of gains in [0.001, 1]
    eye, look = L.framing(cloud, up=(0, 0, 1), side=(1, -1, 0), elevation_deg=25.0)
    assert not np.all((eye >= cloud.min(axis=0)) & (eye <= cloud.max(axis=0)))
    assert _cone_half_angles(eye, look, cloud).max() <= L.FIELD_OF_VIEW_DEG / 2 + 1e-6


def test_flight_camera_frames_start_target_and_the_flight(written):
    path, sc, traj, _ = written
    pts = L.scene_points(path)[L.FLIGHT_APP]
    np.testing.assert_allclose(pts[0], sc.start, atol=1e-5)
    np.testing.assert_allclose(pts[1], sc.target, atol=1e-5)
    assert len(pts) == 2 + 3 * len(traj.t)  # the quadrotor's, payload's and leader's paths
    eye, look = L.framing(pts, up=(0, 0, -1), side=L.flight_side(pts))
    for p in (sc.start, sc.target, traj.quad_pos[-1], traj.payload_pos[0]):
        assert _cone_half_angles(eye, look, np.asarray(p, dtype=np.float64)[None]).max() <= L.FIELD_OF_VIEW_DEG / 2
