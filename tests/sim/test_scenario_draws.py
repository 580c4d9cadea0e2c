"""Scenario draws (sim/scenario_draws.py): seeds, splits, redraws, noise, failures."""

import dataclasses

import numpy as np
import pytest

from pso_payload.sim.closed_loop import Setup, simulate
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.plant import VehicleParams, slices
from pso_payload.sim.plant_massmatrix import point_positions
from pso_payload.sim.scenario_draws import (
    HELD_OUT_BASE, SWING_LIFT, ScenarioConfig, ScenarioError, draw, held_out, held_out_seeds, training, training_seeds,
)

V = VehicleParams()
FAMILY = ScenarioConfig(distribution="family", train=8)
NOISY = ScenarioConfig(distribution="family", train=4, position_noise=0.3, attitude_noise=0.05, swing_noise=0.2)


def test_training_and_held_out_seeds_never_overlap():
    held = set(held_out_seeds(1000).tolist())
    assert min(held) == HELD_OUT_BASE and len(held) == 1000
    for job_seed in range(200):
        tr = training_seeds(job_seed, 32)
        assert len(set(tr.tolist())) == 32 and np.all(tr < HELD_OUT_BASE) and not held & set(tr.tolist())
    np.testing.assert_array_equal(training_seeds(3, 8), training_seeds(3, 8))
    assert not np.array_equal(training_seeds(3, 8), training_seeds(4, 8))


def test_family_draws_redraw_the_field_and_the_moving_obstacles():
    a, b = draw("paper", 17, FAMILY, V), draw("paper", 18, FAMILY, V)
    assert a.obstacles.n == b.obstacles.n == make_layout("paper").obstacles.n
    assert not np.allclose(a.obstacles.center, b.obstacles.center)
    speeds = np.linalg.norm(a.obstacles.velocity[a.obstacles.moving], axis=1)
    assert speeds.size == 6 and np.all((speeds >= 0.001) & (speeds <= 0.5))  # §IV
    again = draw("paper", 17, FAMILY, V)
    np.testing.assert_array_equal(a.obstacles.packed(), again.obstacles.packed())
    assert a.disturbance_seed == again.disturbance_seed != b.disturbance_seed


def test_fixed_distribution_keeps_the_named_field():
    cfg = ScenarioConfig(distribution="fixed", train=3, position_noise=0.2)
    scs = training("paper", 0, cfg, V)
    for s in scs:
        np.testing.assert_array_equal(s.obstacles.packed(), make_layout("paper").obstacles.packed())
    assert len({tuple(s.start) for s in scs}) == 3  # the noise differs
    single = training("paper", 0, ScenarioConfig(), V)  # today's setting: the named layout itself
    assert len(single) == 1 and single[0].name == "paper" and single[0].initial_state is None


def test_initial_state_noise_has_the_stated_distribution():
    cfg = ScenarioConfig(distribution="fixed", train=2, position_noise=0.3, attitude_noise=0.05, swing_noise=0.2)
    scs = held_out("paper", cfg, V, m=300)
    sl = slices(V.n)
    quads = np.array([s.initial_state[:3] for s in scs])
    np.testing.assert_allclose(quads[:, :2].std(axis=0), 0.3, rtol=0.15)  # the start offset
    np.testing.assert_allclose(quads[:, 2], -V.cable_length - SWING_LIFT)  # lifted so the payload can swing
    for s in scs[:20]:
        pts = point_positions(V, s.initial_state)
        np.testing.assert_allclose(pts[-1], s.start, atol=1e-12)  # Scenario.start is where the payload is
        assert np.all(pts[1:, 2] < -SWING_LIFT + 1e-12)  # the whole cable hangs above the lift
        R = s.initial_state[sl["R"]].reshape(3, 3)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    roll = np.array([np.arctan2(s.initial_state[sl["R"]][7], s.initial_state[sl["R"]][8]) for s in scs])
    assert roll.std() == pytest.approx(0.05, rel=0.2)
    tilt = np.array([np.arccos(s.initial_state[sl["q"]][2]) for s in scs])  # first link from the vertical
    assert tilt.mean() == pytest.approx(0.2 * np.sqrt(2 / np.pi), rel=0.15)  # |N(0, s^2)| has mean s sqrt(2/pi)


def test_noisy_scenarios_fly(tmp_path):
    scs = training("paper", 1, dataclasses.replace(NOISY, distribution="fixed"), V)
    g = np.array([[0.006, 0.046, 0.936, 0.229, 0.995, 0.652]])
    setup = Setup(sim=dataclasses.replace(Setup().sim, horizon_mode="fixed", horizon=20.0))
    r = simulate(scs, g, setup=setup)
    assert r.J.shape == (4, 1) and np.all(np.isfinite(r.J))
    assert np.all(r.t_end[:, 0] > 5.0)  # a noisy start is no immediate failure (the ground, the swing limit)
    quiet = simulate(make_layout("paper"), g, setup=setup)
    assert not np.allclose(r.J[:, 0], quiet.J[0])


def test_a_family_that_cannot_be_drawn_names_family_seed_and_reason():
    with pytest.raises(ScenarioError, match=r"scenario family 'dense', seed 5: cannot draw it .*could not place"):
        draw("dense", 5, FAMILY, V, overrides={"n_static": 400, "max_tries": 20})


@pytest.mark.parametrize("kwargs, key", [
    ({"distribution": "random"}, "scenario.distribution"), ({"train": 0}, "scenario.train"),
    ({"aggregate": "median"}, "scenario.aggregate"), ({"alpha": 1.0}, "scenario.alpha"),
    ({"position_noise": -1.0}, "scenario.position_noise"), ({"train": 4}, "scenario.train > 1"),
])
def test_bad_scenario_config(kwargs, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        ScenarioConfig(**kwargs)
