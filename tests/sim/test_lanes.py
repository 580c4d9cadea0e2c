"""The lane kernel (kernel_lanes.fly_lanes, plant_lanes) against the scalar reference (kernel.fly_batch): bitwise.

The lane kernel flies LANES flights side by side with one vectorised RK4 call for all of them; it must give
every output and every recorded row bit for bit as the scalar kernel does, on every status, cost, planner
option, disturbance, recording, pruning bound and batch shape (docs/model.md §15).
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pso_payload.sim import closed_loop, lanes_source
from pso_payload.sim.closed_loop import BatchResult, simulate
from pso_payload.sim.cost import CostConfig
from pso_payload.sim.kernel_lanes import lanes_fly, shares_for
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.leader import LeaderParams
from pso_payload.sim.obstacles import Obstacles
from pso_payload.sim.plant import VehicleParams, hanging_state, plant_work, project, rk4_step
from pso_payload.sim.plant_lanes import GENERATED, LANES, rk4_lanes_3
from pso_payload.sim.scenario import Scenario
from pso_payload.sim.scenario_draws import ScenarioConfig, draw
from pso_payload.sim.sim_config import SimConfig
from pso_payload.sim.statuses import STATUS

from test_regression import cases as regression_cases  # the test directory is on sys.path (pytest's prepend mode)
from test_regression import literal

PLANT_LANES = lanes_source.__file__.replace("lanes_source.py", "plant_lanes.py")
TRAJ = ("t", "quad_pos", "quad_vel", "R", "omega_body", "link_pos", "leader_pos", "leader_vel", "thrust", "torque",
        "attitude_des", "clearance")
GAINS = np.random.default_rng(3).uniform(0.001, 1.0, (40, 6))


def test_the_generated_module_is_current():
    with open(PLANT_LANES) as fh:
        assert fh.read() == lanes_source.module_source(), (
            "plant_lanes.py is stale: python -m pso_payload.sim.lanes_source > src/pso_payload/sim/plant_lanes.py")
    assert GENERATED == lanes_source.GENERATED and LANES == lanes_source.LANES >= 16


def _state(rng, spread):
    s = hanging_state(VehicleParams(), rng.uniform(-5, 5, 3)) + spread * rng.standard_normal(36)
    project(s, 3)
    return s


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), lanes=st.integers(1, LANES), spread=st.sampled_from([0.0, 0.05, 0.5, 3.0]),
       dt=st.sampled_from([0.001, 0.01, 0.05]))
def test_each_lane_is_bitwise_the_scalar_rk4_step(seed, lanes, spread, dt):
    rng = np.random.default_rng(seed)
    veh = VehicleParams(m_q=rng.uniform(0.5, 2.0), link_masses=tuple(rng.uniform(0.01, 0.5, 3)),
                        link_lengths=tuple(rng.uniform(0.1, 1.0, 3)))
    S = np.array([_state(rng, spread) for _ in range(LANES)])
    U = np.zeros((7, LANES))
    U[0] = rng.uniform(0.0, 40.0, LANES)
    U[1:] = rng.normal(0.0, 0.05, (6, LANES))
    X, Y = S.T.ravel().copy(), np.full(36 * LANES, np.nan)
    rec = veh.record()
    for _ in range(3):
        rk4_lanes_3(X, U.ravel(), rec, dt, Y, lanes)
        X[:36 * LANES] = Y
    ws = plant_work(3)
    for l in range(lanes):
        s = S[l].copy()
        for _ in range(3):
            rk4_step(s, *U[:, l], rec, dt, ws)
        assert np.array_equal(s, Y.reshape(36, LANES)[:, l], equal_nan=True), f"lane {l} of {lanes}"


def _same(a: BatchResult, b: BatchResult, label: str):
    for f in BatchResult.FIELDS:
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f"{label}: {f}"
    assert a.trajectories.keys() == b.trajectories.keys()
    for i in a.trajectories:
        for f in TRAJ:
            assert np.array_equal(getattr(a.trajectories[i], f), getattr(b.trajectories[i], f)), f"{label}: traj {i} {f}"


@pytest.mark.parametrize("name", sorted(regression_cases()))
def test_the_lane_kernel_equals_the_scalar_kernel_on_the_regression_cases(name):
    scenario, gains, record, kwargs = regression_cases()[name]
    kw = literal(kwargs)
    _same(simulate(scenario, gains, record=record, kernel="scalar", **kw),
          simulate(scenario, gains, record=record, kernel="lanes", **kw), name)


PLANNERS = {"paper": LeaderParams(), "whole_body": LeaderParams(whole_body=True), "cbf": LeaderParams(cbf=True),
            "zv": LeaderParams(shaper="zv"), "all": LeaderParams(whole_body=True, cbf=True, shaper="zv")}


@pytest.mark.parametrize("planner", sorted(PLANNERS))
def test_the_lane_kernel_equals_the_scalar_kernel_with_every_planner_option(planner):
    scen = make_layout("paper")
    kw = dict(planner=PLANNERS[planner])
    _same(simulate(scen, GAINS[:20], record=(0, 19), kernel="scalar", **kw),
          simulate(scen, GAINS[:20], record=(0, 19), kernel="lanes", **kw), planner)


@pytest.mark.parametrize("cost", ["delivery", "safe", "time"])
def test_the_lane_kernel_equals_the_scalar_kernel_on_a_batch_of_drawn_scenarios_with_bounds(cost):
    """8 held-out-like draws x 40 particles (more flights than lanes: lanes refill), pruning bounds, gusts."""
    cfg = ScenarioConfig(distribution="family", position_noise=0.2, attitude_noise=0.05, swing_noise=0.1)
    scens = [draw("paper", 900 + k, cfg, VehicleParams()) for k in range(8)]
    kw = dict(cost=CostConfig(kind=cost), sim=SimConfig(disturbance="gusts", gust_std=0.5))
    bound = np.where(np.arange(40) % 3 == 0, np.inf, 3000.0)  # a running J of ~1e4 crosses 3000 mid-flight
    a = simulate(scens, GAINS, bound=bound, record=(2,), kernel="scalar", **kw)
    b = simulate(scens, GAINS, bound=bound, record=(2,), kernel="lanes", **kw)
    _same(a, b, cost)
    assert len(set(a.status.ravel())) >= 3, "the cases should cover several statuses"
    assert np.any(a.status == STATUS.index("pruned"))


@pytest.mark.parametrize("n", [1, 2, 5, 8, 17, 33])
def test_batches_of_every_size_fly_the_same(n):
    scen = make_layout("static")
    _same(simulate(scen, GAINS[:n], kernel="scalar"), simulate(scen, GAINS[:n], kernel="lanes"), f"N={n}")


def test_kernel_choice_and_coverage():
    assert lanes_fly(3) and not lanes_fly(1) and not lanes_fly(5)
    assert shares_for(1) == 1 and 1 <= shares_for(1000)
    with pytest.raises(ValueError, match="kernel must be one of lanes, scalar"):
        simulate(make_layout("paper"), GAINS[:1], kernel="simd")


def test_scenarios_without_obstacles_and_of_different_obstacle_counts_fly_the_same():
    empty = Scenario(name="empty", start=np.zeros(3), target=np.array([10.0, 5.0, -3.0]), obstacles=Obstacles.empty())
    for scens in ([empty], [empty, make_layout("paper"), make_layout("sparse")]):
        _same(simulate(scens, GAINS[:21], record=(3,), kernel="scalar"),
              simulate(scens, GAINS[:21], record=(3,), kernel="lanes"), f"{len(scens)} scenario(s)")


@pytest.mark.parametrize("shares", [None, 1, 3, 7])
def test_every_thread_count_and_share_count_flies_the_same(shares, monkeypatch):
    """The shares take their flights from one counter (kernel_lanes: whichever lane or thread is free), so the
    results must not depend on how many threads fly them or how many shares there are (more shares than threads:
    a thread flies several in turn); each flight must be flown exactly once."""
    scens = [make_layout("paper"), make_layout("sparse")]
    ref = simulate(scens, GAINS[:23], record=(4,), kernel="scalar")
    if shares is not None:
        monkeypatch.setattr(closed_loop, "shares_for", lambda flights: shares)
    prev = numba.get_num_threads()
    try:
        for threads in range(1, numba.config.NUMBA_NUM_THREADS + 1):
            numba.set_num_threads(threads)
            for _ in range(2):
                _same(ref, simulate(scens, GAINS[:23], record=(4,), kernel="lanes"), f"{threads} thread(s)")
    finally:
        numba.set_num_threads(prev)
