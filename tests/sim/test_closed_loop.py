"""The whole hierarchy, batched over the swarm (paper §III-§IV)."""

import numba
import numpy as np
import pytest

from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.control import paper_printed_control
from pso_payload.sim.fitness import make_fitness
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.obstacles import Obstacles, distances
from pso_payload.sim.presets import paper_literal
from pso_payload.sim.scenario import Scenario
from pso_payload.sim.sim_config import SimConfig
from pso_payload.sim.statuses import COLLISION, DIVERGED, REACHED, STUCK

GOOD = np.array([0.006, 0.046, 0.936, 0.229, 0.995, 0.652])  # flies `paper` with the defaults (a DE optimum)
GOOD_LITERAL = np.array([1.0, 1.0, 1.0, 0.2357, 0.2357, 0.2357])  # flies `paper` in the paper-literal setting
WEAK = np.array([0.001, 0.001, 0.001, 1.0, 1.0, 1.0])  # almost no repulsion: hits the first obstacle
LITERAL = paper_literal()


@pytest.fixture(scope="module")
def paper():
    return make_layout("paper")


def test_default_presets_fly_the_payload_to_the_target_on_the_paper_layout(paper):
    res = simulate(paper, GOOD[None], record=[0])
    assert res.status[0] == REACHED
    assert res.final_error[0] < 0.05  # metres from [45, 60, -10]
    assert res.min_clearance[0] > SimConfig().collision_margin
    assert res.max_swing[0] < SimConfig().swing_limit
    assert np.isfinite(res.settling_time[0])
    tr = res.trajectories[0]
    np.testing.assert_allclose(tr.payload_pos[0], paper.start, atol=1e-12)
    assert np.linalg.norm(tr.payload_pos[-1] - paper.target) < 0.1
    # the quadrotor tracks the leader closely (eq 27 error)
    assert np.abs(tr.tracking_error).max() < 0.5
    xy = tr.obstacle_xy
    assert xy.shape == (len(tr.t), paper.obstacles.n, 2)
    np.testing.assert_allclose(xy[-1], paper.obstacles.centers_at(tr.t[-1]))


def test_fitness_is_the_integral_of_t_times_the_payload_error(paper):
    setup = paper_literal(record_every=1, early_stop=False, horizon=30.0)  # cost = time: J alone
    res = simulate(paper, GOOD_LITERAL[None], setup=setup, record=[0])
    tr = res.trajectories[0]
    e = np.linalg.norm(tr.payload_error, axis=1)
    # the recording holds steps 0..K-1; the kernel adds the last trapezoid up to T
    J_rec = np.trapezoid(tr.t * e, tr.t)
    assert res.J[0] == pytest.approx(J_rec, rel=2e-3)
    assert res.J[0] > J_rec


def test_collision_ends_only_that_particle(paper):
    alone = simulate(paper, GOOD[None])
    batch = simulate(paper, np.stack([WEAK, GOOD, WEAK]))
    assert list(batch.status) == [COLLISION, REACHED, COLLISION]
    assert batch.J[1] == alone.J[0]  # bitwise: particles never disturb each other
    assert batch.min_clearance[0] < SimConfig().collision_margin
    assert batch.J[0] > batch.J[1]


def test_penalty_exceeds_the_do_nothing_cost(paper):
    res = simulate(paper, WEAK[None])
    T = res.horizon[0]  # the scenario's own horizon (sim.horizon_mode = scenario)
    e0 = np.linalg.norm(np.asarray(paper.target) - paper.start)
    assert res.J[0] > e0 * T**2 / 2


def test_divergence_is_a_status_not_an_exception(paper):
    res = simulate(paper, np.stack([GOOD, GOOD]), sim=SimConfig(tilt_limit=0.05))
    assert list(res.status) == [DIVERGED, DIVERGED]
    assert np.all(np.isfinite(res.J)) and np.all(res.t_end < 10.0)


def test_paper_printed_gains_lag_and_collide(paper):
    """§IV's gains in SI units: the quadrotor falls metres behind the leader and hits an obstacle."""
    res = simulate(paper, GOOD[None], control=paper_printed_control(), record=[0])
    assert res.status[0] == COLLISION
    assert np.abs(res.trajectories[0].tracking_error).max() > 1.0


def wall_scenario():
    wall = Obstacles.box((15.0, 0.0), (1.0, 10.0))
    return Scenario(name="wall", start=np.zeros(3), target=np.array([30.0, 0.0, -10.0]), obstacles=wall,
                    region=((5.0, 25.0), (-15.0, 15.0)))


def test_leader_in_a_local_minimum_is_reported_stuck():
    """A leader that stops in front of a wall (the field at the leader, as the paper-literal planner has it)."""
    setup = paper_literal()
    res = simulate(wall_scenario(), np.array([[1.0, 1.0, 1.0, 0.05, 0.05, 0.05]]), setup=setup)
    assert res.status[0] == STUCK
    assert res.t_end[0] < setup.sim.horizon


def test_kernel_clearance_matches_numpy_geometry(paper):
    sim = SimConfig(record_every=1, early_stop=False, horizon_mode="fixed", horizon=40.0)
    res = simulate(paper, GOOD[None], sim=sim, record=[0])
    tr = res.trajectories[0]
    best = np.inf
    for k in range(0, len(tr.t), 5):
        d_quad = distances(paper.obstacles, tr.t[k], tr.quad_pos[k][None])[0].min() - 0.25
        d_pay = distances(paper.obstacles, tr.t[k], tr.payload_pos[k][None])[0].min() - 0.05
        best = min(best, d_quad, d_pay)
    assert res.min_clearance[0] <= best + 1e-12  # the kernel also checks every cable segment
    assert res.min_clearance[0] > best - 0.3


def test_results_are_deterministic_and_thread_independent(paper):
    rng = np.random.default_rng(0)
    G = rng.uniform(0.001, 1.0, (8, 6))
    a = simulate(paper, G, sim=SimConfig(horizon_mode="fixed", horizon=20.0))
    prev = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        b = simulate(paper, G, sim=SimConfig(horizon_mode="fixed", horizon=20.0))
    finally:
        numba.set_num_threads(prev)
    np.testing.assert_array_equal(a.J, b.J)
    np.testing.assert_array_equal(a.status, b.status)


def test_gusts_are_seeded(paper):
    sim = SimConfig(disturbance="gusts", gust_std=1.0, horizon_mode="fixed", horizon=30.0)
    a = simulate(paper, GOOD[None], sim=sim)
    b = simulate(paper, GOOD[None], sim=sim)
    c = simulate(paper, GOOD[None], sim=SimConfig(horizon_mode="fixed", horizon=30.0))
    assert a.J[0] == b.J[0] != c.J[0]


def test_make_fitness_returns_one_value_per_particle(paper):
    fit = make_fitness(paper, sim=SimConfig(horizon_mode="fixed", horizon=10.0))
    out = fit(np.tile(GOOD, (5, 1)))
    assert out.shape == (5,) and np.all(out == out[0])
    assert fit.last.status.shape == (5,)


@pytest.mark.parametrize(
    "gains, match",
    [
        (np.ones((3, 5)) * 0.5, r"shape \(N, 6\)"),
        (np.full((2, 6), 1.5), r"\[0.001, 1.0\]"),
        (np.full((2, 6), np.nan), "finite"),
        (np.zeros((0, 6)), "at least one"),
    ],
)
def test_bad_gains_fail_before_simulating(paper, gains, match):
    with pytest.raises(ValueError, match=match):
        simulate(paper, gains)


@pytest.mark.parametrize(
    "kwargs, key",
    [({"dt": 0.0}, "sim.dt"), ({"dt": 0.05}, "sim.dt"), ({"horizon": -1.0}, "sim.horizon"),
     ({"disturbance": "wind"}, "sim.disturbance"), ({"record_every": 0}, "sim.record_every"),
     ({"force_dis": (1.0, 2.0)}, "sim.force_dis"), ({"torque_dis": (0.0, float("nan"), 0.0)}, "sim.torque_dis"),
     ({"collision_margin": -0.1}, "sim.collision_margin")],
)
def test_bad_sim_config_fails_with_the_key(kwargs, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        SimConfig(**kwargs)


def test_record_index_out_of_range(paper):
    with pytest.raises(ValueError, match="record"):
        simulate(paper, GOOD[None], record=[3])


def test_collision_margin_makes_near_misses_collisions(paper):
    """sim.collision_margin inflates every body: a flight that skims obstacles becomes a collision."""
    skim = np.array([0.001, 0.001, 0.884, 0.4545, 0.8132, 0.6553])  # paper-literal PSO optimum: 6 mm clearance
    res = simulate(paper, np.stack([skim, GOOD_LITERAL]), setup=LITERAL)
    assert res.status[0] == REACHED and 0 < res.min_clearance[0] < 0.05
    margin = 0.5 * (res.min_clearance[0] + res.min_clearance[1])
    strict = simulate(paper, np.stack([skim, GOOD_LITERAL]), setup=paper_literal(collision_margin=margin))
    assert list(strict.status) == [COLLISION, REACHED]


def test_gusts_are_an_ornstein_uhlenbeck_process_with_the_stated_std_and_correlation():
    from pso_payload.sim.sim_config import disturbance_series

    sim = SimConfig(disturbance="gusts", gust_std=0.8, gust_tau=2.0, horizon_mode="fixed", horizon=4000.0,
                    force_dis=(1.0, 0.0, 0.0))
    g = disturbance_series(sim)[:, :3]
    np.testing.assert_allclose(g.mean(axis=0), [1.0, 0.0, 0.0], atol=0.1)  # mean = force_dis
    np.testing.assert_allclose(g.std(axis=0), 0.8, rtol=0.1)
    lag = int(2.0 / sim.dt)  # one correlation time: autocorrelation e^-1
    x = g[:, 1] - g[:, 1].mean()
    assert np.dot(x[:-lag], x[lag:]) / np.dot(x, x) == pytest.approx(np.exp(-1), abs=0.08)
