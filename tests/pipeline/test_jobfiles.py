"""Writers and readers: atomic files, Parquet schemas and units, the rerun recording read back with
rerun's own reader (entities, row counts, columnar chunks) and ``rerun rrd verify``."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from pso_payload.optim.base import Budget
from pso_payload.optim.registry import optimise
from pso_payload.pipeline import recording as rec
from pso_payload.pipeline import jobfiles as jf
from pso_payload.pipeline.jobdir import RECORDING, SUMMARY, TMP_PREFIX, TRAJECTORY
from pso_payload.sim.gains import GAIN_NAMES
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.obstacles import Obstacles
from pso_payload.sim.sim_config import SimConfig

GOOD_GAINS = np.array([[0.006, 0.046, 0.936, 0.229, 0.995, 0.652]])  # fly the paper layout to the target (defaults)


@pytest.fixture(scope="module")
def flight():
    sc = make_layout("paper")
    sim = SimConfig(dt=0.01, horizon=60.0)
    res = simulate(sc, GOOD_GAINS, sim=sim, record=[0])
    return sc, res.trajectories[0], res


@pytest.fixture(scope="module")
def swarm():
    def sphere(x):
        return np.sum((x - 0.3) ** 2, axis=1) * 1e4 + 1.0

    return optimise("classic", sphere, np.array([[0.001, 1.0]] * 6), Budget(particles=5, iterations=4),
                    np.random.default_rng(0))


# --------------------------------------------------------------------------- atomic writes


def test_atomic_path_replaces_only_on_success(tmp_path):
    target = tmp_path / "a.json"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with jf.atomic_path(target) as tmp:
            tmp.write_text("half-writ")
            raise RuntimeError("killed")
    assert target.read_text() == "old"
    assert list(tmp_path.glob(f"{TMP_PREFIX}*")) == []
    with jf.atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.name.startswith(TMP_PREFIX)
        tmp.write_text("new")
    assert target.read_text() == "new"


def test_clean_tmp_removes_leftovers_of_killed_writers(tmp_path):
    (tmp_path / f"{TMP_PREFIX}trajectory.parquet-123").write_bytes(b"PAR1")
    (tmp_path / f"{TMP_PREFIX}runs.parquet-123").write_bytes(b"PAR1")  # not a job output: someone else's
    (tmp_path / "summary.json").write_text("{}")
    removed = jf.clean_tmp(tmp_path, (SUMMARY, TRAJECTORY))
    assert len(removed) == 1 and sorted(p.name for p in tmp_path.iterdir()) == [f"{TMP_PREFIX}runs.parquet-123",
                                                                                "summary.json"]


def test_json_has_no_nan(tmp_path):
    jf.write_json(tmp_path / "s.json", {"a": math.nan, "b": np.float64(1.5), "c": [np.inf, 2], "d": np.int64(3),
                                        "e": np.bool_(True), "f": np.arange(2)})
    text = (tmp_path / "s.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": 1.5, "c": [None, 2], "d": 3, "e": True, "f": [0, 1]}


def test_unit_of_suffixes():
    assert jf.unit_of("t_s") == "s"
    assert jf.unit_of("quad_vx_m_s") == "m/s"
    assert jf.unit_of("omega_x_rad_s") == "rad/s"
    assert jf.unit_of("payload_err_x_m") == "m"
    assert jf.unit_of("roll_rad") == "rad"
    assert jf.unit_of("thrust_N") == "N"
    assert jf.unit_of("torque_z_Nm") == "N m"
    assert jf.unit_of("moving") is None


# --------------------------------------------------------------------------- tables


def test_trajectory_table_columns_units_and_values(tmp_path, flight):
    sc, traj, res = flight
    jf.write_table(tmp_path / TRAJECTORY, jf.trajectory_table(traj, {"config_hash": "abc"}))
    df = jf.read_table(tmp_path / TRAJECTORY)
    n = traj.link_pos.shape[1]
    xyz = "xyz"
    expected = ["t_s", *(f"quad_{a}_m" for a in xyz), *(f"quad_v{a}_m_s" for a in xyz), "roll_rad", "pitch_rad",
                "yaw_rad", "roll_des_rad", "pitch_des_rad", *(f"omega_{a}_rad_s" for a in xyz),
                *(f"link{i}_{a}_m" for i in range(1, n + 1) for a in xyz), *(f"payload_{a}_m" for a in xyz),
                *(f"leader_{a}_m" for a in xyz), *(f"leader_v{a}_m_s" for a in xyz), "thrust_N",
                *(f"torque_{a}_Nm" for a in xyz), *(f"payload_err_{a}_m" for a in xyz),
                *(f"quad_err_{a}_m" for a in xyz), *(f"tracking_err_{a}_m" for a in xyz), "payload_err_norm_m",
                "swing_rad", "clearance_m"]
    assert list(df.columns) == expected
    assert len(df) == len(traj.t) and np.all(np.diff(df["t_s"]) > 0)
    units = jf.read_units(tmp_path / TRAJECTORY)
    assert set(units) == set(expected) and units["quad_vx_m_s"] == "m/s" and units["torque_x_Nm"] == "N m"
    meta = pq.read_schema(tmp_path / TRAJECTORY).metadata
    assert json.loads(meta[b"units"])["thrust_N"] == "N"
    assert json.loads(meta[b"target_m"]) == sc.target.tolist() and meta[b"config_hash"] == b"abc"
    # link n is the payload; errors are target - position
    for a in xyz:
        np.testing.assert_array_equal(df[f"link{n}_{a}_m"], df[f"payload_{a}_m"])
    tgt = dict(zip(xyz, sc.target))
    for a in xyz:
        np.testing.assert_allclose(df[f"payload_err_{a}_m"], tgt[a] - df[f"payload_{a}_m"], atol=1e-12)
    # the good gains land the payload: last row within the settle radius, as the simulator says
    last = df.iloc[-1]
    assert last["payload_err_norm_m"] < 0.25
    assert res.status[0] == 0 and np.isfinite(res.settling_time[0])


def test_convergence_and_particles_tables(tmp_path, swarm):
    jf.write_table(tmp_path / "c.parquet", jf.convergence_table(swarm, "classic", 3, "paper"))
    c = jf.read_table(tmp_path / "c.parquet")
    assert list(c.columns) == ["iteration", "gbest", "mean_fitness", "best_fitness", "pruned", "w", "c1", "c2",
                               "mean_abs_velocity", "diversity", "variant", "seed", "layout"]
    np.testing.assert_array_equal(c["pruned"], swarm.pruned)
    assert list(c["iteration"]) == [0, 1, 2, 3]
    assert (c["variant"] == "classic").all() and (c["seed"] == 3).all() and (c["layout"] == "paper").all()
    assert np.all(np.diff(c["gbest"]) <= 0)
    np.testing.assert_array_equal(c["gbest"], swarm.gbest)
    jf.write_table(tmp_path / "p.parquet", jf.particles_table(swarm))
    p = jf.read_table(tmp_path / "p.parquet")
    assert list(p.columns) == ["iteration", "particle", *GAIN_NAMES, "fitness", "pruned"]
    np.testing.assert_array_equal(p["pruned"], ~np.asarray(swarm.exact).reshape(-1))
    assert len(p) == 4 * 5
    row = p[(p.iteration == 2) & (p.particle == 3)].iloc[0]
    np.testing.assert_array_equal(row[list(GAIN_NAMES)].to_numpy(float), swarm.positions[2, 3])
    assert row["fitness"] == swarm.fitness[2, 3]


def test_obstacles_table(tmp_path):
    ob = Obstacles.concat(Obstacles.box((10, 20), (1, 2)), Obstacles.cylinder((5, 6), 1.5, velocity=(0.1, -0.2)))
    jf.write_table(tmp_path / "o.parquet", jf.obstacles_table(ob, 80.0, 42.0))
    o = jf.read_table(tmp_path / "o.parquet")
    assert list(o.columns) == ["index", "kind", "cx_m", "cy_m", "hx_m", "hy_m", "r_m", "z_lo_m", "z_hi_m",
                               "vx_m_s", "vy_m_s", "moving", "horizon_s", "t_end_s"]
    assert list(o["kind"]) == ["box", "cylinder"] and list(o["moving"]) == [False, True]
    assert o["r_m"].tolist() == [0.0, 1.5] and o["hy_m"].tolist() == [2.0, 0.0]
    assert (o["horizon_s"] == 80.0).all() and (o["t_end_s"] == 42.0).all()
    assert jf.read_units(tmp_path / "o.parquet")["vx_m_s"] == "m/s"


def test_parquet_bytes_depend_on_content_only(tmp_path, swarm):
    jf.write_table(tmp_path / "a.parquet", jf.particles_table(swarm))
    jf.write_table(tmp_path / "b.parquet", jf.particles_table(swarm))
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()


def test_quaternions_match_scipy():
    from scipy.spatial.transform import Rotation

    R = Rotation.random(500, random_state=3)
    q = rec._quaternions(R.as_matrix())
    np.testing.assert_allclose(np.abs(np.sum(q * R.as_quat(), axis=1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(rec._quaternions(np.eye(3)[None]), [[0, 0, 0, 1]])


# --------------------------------------------------------------------------- recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory, flight, swarm):
    sc, traj, _ = flight
    path = tmp_path_factory.mktemp("rrd") / RECORDING
    rec.write_recording(path, sc, traj, swarm, recording_id="test")
    return path, sc, traj


def test_recording_entities_and_row_counts(recording, swarm):
    path, sc, traj = recording
    info = rec.read_recording(path)
    assert info["recordings"] == 2 and info["blueprints"] == 2  # the flight's and the optimiser's (recording.py)
    ents = info["entities"]
    T = len(traj.t)
    sim_time = ["world/quadrotor", "world/cable", "world/links", "world/payload", "world/leader",
                "flight/errors/payload", "flight/errors/quadrotor", "flight/control/thrust", "flight/control/torque",
                "flight/swing/angle", "flight/clearance/min"]
    for e in sim_time:
        assert ents[f"/{e}"]["rows"] == T, e
        assert ents[f"/{e}"]["timelines"] == ["sim_time"], e
        assert ents[f"/{e}"]["chunks"] <= 4, f"{e}: not columnar"
    K = len(swarm.gbest)
    for e in ("optimiser/fitness/gbest", "optimiser/fitness/mean", "optimiser/swarm/particles"):
        assert ents[f"/{e}"]["rows"] == K and ents[f"/{e}"]["timelines"] == ["iteration"], e
    for e in ("optimiser/coefficients/w", "optimiser/coefficients/c1", "optimiser/coefficients/c2"):
        assert ents[f"/{e}"]["rows"] == K - 1  # row 0 (initial swarm) has no coefficients
    static = ["world", "world/target", "world/start", "world/quadrotor/body", "world/paths/leader",
              "world/obstacles/static/boxes", "world/obstacles/static/cylinders"]
    for e in static:
        assert ents[f"/{e}"]["static_rows"] >= 1 and ents[f"/{e}"]["rows"] == 0, e
    assert sc.obstacles.moving.any()
    moving = [e for e in ents if e.startswith("/world/obstacles/moving/")]
    assert moving and all(ents[e]["rows"] == T for e in moving)


def test_recording_verifies_and_an_empty_file_does_not(recording, tmp_path):
    path, _, _ = recording
    ok, out = rec.verify_recording(path)
    assert ok, out
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    ok, out = rec.verify_recording(empty)
    assert not ok and "0 files verified" in out  # exit code 0, but not "1 file verified"
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(path.read_bytes()[:100])
    assert not rec.verify_recording(cut)[0]


def test_recording_component_values(recording):
    """Positions in the file are the trajectory's (read back through rerun's dataframe reader)."""
    from rerun.chunk import RrdReader

    path, _, traj = recording
    reader = RrdReader(str(path))
    flight = next(st for st in reader.recordings() if st.application_id == rec.FLIGHT_APP)
    store = reader.stream(store=flight).collect()
    df = store.reader("sim_time", contents="/world/payload").to_pandas()
    col = next(c for c in df.columns if c.endswith("Points3D:positions"))
    got = np.array([np.stack(list(v))[0] for v in df[col]], dtype=np.float64)
    np.testing.assert_allclose(got, traj.payload_pos, rtol=0, atol=1e-5)  # float32 in the file
