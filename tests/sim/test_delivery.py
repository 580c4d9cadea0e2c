"""cost=delivery (docs/model.md §14) and the scenario horizon (§5): a timeout is a failure whose penalty grows with
the remaining error, the peak-swing term never decreases, pruning stays exact, each scenario flies its own horizon."""

import dataclasses
import math

import numpy as np
import pytest

from pso_payload.sim.closed_loop import Setup, horizons, simulate
from pso_payload.sim.cost import CostConfig
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.limits import min_flight_time
from pso_payload.sim.scenario import Scenario
from pso_payload.sim.sim_config import SimConfig
from pso_payload.sim.statuses import COLLISION, DIVERGED, PRUNED, REACHED, STUCK, SWING, TIMEOUT
from pso_payload.sim.steps import barrier

GOOD = np.array([0.006, 0.046, 0.936, 0.229, 0.995, 0.652])  # arrives on `paper` with the defaults
HAND_SET = np.array([0.6, 0.6, 0.6, 0.05, 0.05, 0.05])  # slow: times out on `paper`
DELIVERY = Setup()  # the defaults: cost=delivery, scenario horizon


@pytest.fixture(scope="module")
def paper():
    return make_layout("paper")


@pytest.fixture(scope="module")
def flights(paper):
    """GOOD, HAND_SET, another optimum, 8 perturbations of the two, 2 slow and 3 random gain vectors on `paper`, under delivery and under time (same flights)."""
    rng = np.random.default_rng(19)
    other = np.array([0.23147, 0.17491, 0.0684, 0.20707, 0.93166, 0.79367])  # another arriving optimum
    near = [np.clip(g * np.exp(rng.normal(0, 0.05, (4, 6))), 0.001, 1) for g in (GOOD, other)]  # some collide
    slow = [[0.6, 0.6, 0.6, 0.03, 0.03, 0.03], [0.3, 0.3, 0.3, 0.05, 0.05, 0.05]]
    G = np.vstack([GOOD, HAND_SET, other, *near, slow, rng.uniform(0.001, 1.0, (3, 6))])
    return G, simulate(paper, G, setup=DELIVERY), simulate(paper, G, setup=dataclasses.replace(
        DELIVERY, cost=CostConfig(kind="time")))


def _e0(sc):
    return float(np.linalg.norm(np.asarray(sc.target) - np.asarray(sc.start)))


def test_delivery_J_is_time_J_plus_clearance_barrier_peak_swing_and_timeout_penalty(paper, flights):
    _, d, t = flights
    np.testing.assert_array_equal(d.status, t.status)  # the cost does not change a flight (no bound)
    T, e0, ps, sp = d.horizon, _e0(paper), DELIVERY.sim.penalty_scale, DELIVERY.cost.safety_penalty
    timeout = d.status == TIMEOUT
    failed = np.isin(d.status, (COLLISION, DIVERGED, STUCK, SWING))  # eq 25's penalty is in t.J already
    unsafe = failed & (d.status != STUCK)
    assert timeout.any() and unsafe.any()
    P = np.where(timeout, ps * (e0 + d.final_error) * T * T / 2.0, 0.0)
    P += np.where(failed, ps * d.final_error * T * T / 2.0, 0.0) + np.where(unsafe, sp * ps * e0 * T * T / 2.0, 0.0)
    np.testing.assert_allclose(d.J, t.J + DELIVERY.cost.weight * d.barrier + d.swing_cost + P, rtol=1e-12)
    assert np.all(t.swing_cost == 0) and np.all(t.barrier == 0)
    lim, band = DELIVERY.sim.swing_limit, DELIVERY.cost.swing_band
    u = (lim - d.max_swing) / band
    ok = d.status != SWING
    want = DELIVERY.cost.swing_weight * np.where(u < 1, (1 - u) ** 2 / np.maximum(u, 1e-6), 0.0)
    np.testing.assert_allclose(d.swing_cost[ok], want[ok], rtol=1e-9)


def test_a_timeout_costs_more_than_any_arriving_flight_below_the_do_nothing_cost(paper, flights):
    _, d, t = flights
    assert np.sum(d.status == REACHED) >= 2 and np.sum(d.status == TIMEOUT) >= 2, d.status
    D = DELIVERY.sim.penalty_scale * _e0(paper) * d.horizon[0] ** 2 / 2.0  # the do-nothing cost
    arriving = d.J[d.status == REACHED]
    assert np.all(arriving < D)  # the condition of the claim holds for these arriving flights ...
    assert d.J[d.status == TIMEOUT].min() > D > arriving.max()  # ... and every timeout costs more
    # under cost=time nothing separates them: a timeout costs less than the do-nothing cost, only its integral
    assert t.J[t.status == TIMEOUT].min() < D


# final flights of the paper study on `dense` (f6f1271, log box [1e-4, 10]): under eq 25's penalty alone the
# stuck ones (10.5 m short) cost ~182,300, less than this timeout 4.35 m short (196,004.5)
DENSE_TIMEOUT = np.array([0.0209176, 0.809931, 0.0175189, 0.0422324, 0.0904472, 4.15345])  # classic seed 0
DENSE_STUCK = np.array([[0.927179, 1.06465, 0.0926358, 0.0607958, 0.0606466, 0.0874397],  # DE seed 1
                        [0.732991, 0.909932, 0.00484758, 0.0542995, 0.0583436, 0.084576]])  # classic seed 6
DENSE_SWING = np.array([0.890641, 0.00407598, 0.008976, 0.369209, 0.513144, 0.000537142])  # SAPSO seed 7
WIDE = np.array([[1e-4] * 6, [10.0] * 6])


@pytest.fixture(scope="module")
def dense_final():
    sc = make_layout("dense")
    G = np.vstack([DENSE_TIMEOUT, DENSE_STUCK, DENSE_SWING])
    r = simulate(sc, G, setup=DELIVERY, gain_bounds=WIDE)
    np.testing.assert_array_equal(r.status, [TIMEOUT, STUCK, STUCK, SWING])  # the cases this is about
    return sc, G, r


def test_a_stuck_flight_costs_what_flying_on_to_the_horizon_costs(dense_final):
    """stuck (the leader cannot progress) is a safe failure: ended early, it costs the timeout of its held error,
    which is what the same flight costs flown on to the horizon without the stuck test (there it hovers)."""
    sc, G, r = dense_final
    on = simulate(sc, G[1:3], setup=dataclasses.replace(DELIVERY, planner=dataclasses.replace(
        DELIVERY.planner, stuck_time=1e9)), gain_bounds=WIDE)
    np.testing.assert_array_equal(on.status, [TIMEOUT, TIMEOUT])
    np.testing.assert_allclose(on.final_error, r.final_error[1:3], rtol=2e-3)  # it stayed where it got stuck
    np.testing.assert_allclose(r.J[1:3], on.J, rtol=1e-3)
    assert np.all(r.J[1:3] > r.J[0])  # 10.5 m short costs more than 4.35 m short, both safe
    T, ps = r.horizon[0], DELIVERY.sim.penalty_scale
    eq25 = r.J[1:3] - ps * r.final_error[1:3] * T * T / 2  # without the held error's timeout penalty ...
    assert np.all(eq25 < r.J[0])  # ... the stuck flights were the cheaper ones: a failure beat a timeout


def test_a_safety_failure_costs_safety_penalty_do_nothing_costs_more(dense_final):
    sc, G, r = dense_final
    T, e0, ps = r.horizon[0], _e0(sc), DELIVERY.sim.penalty_scale
    D = ps * e0 * T * T / 2
    J = {}
    for sp in (0.0, 1.0, 2.5):
        c = simulate(sc, G, setup=dataclasses.replace(DELIVERY, cost=dataclasses.replace(
            DELIVERY.cost, safety_penalty=sp)), gain_bounds=WIDE)
        np.testing.assert_array_equal(c.status, r.status)  # the cost does not change a flight
        np.testing.assert_array_equal(c.J[:3], r.J[:3])  # safe flights: no safety penalty
        J[sp] = c.J[3]
    assert J[1.0] == r.J[3]  # the default
    assert J[1.0] - J[0.0] == pytest.approx(D, rel=1e-12) and J[2.5] - J[0.0] == pytest.approx(2.5 * D, rel=1e-12)
    # even at safety_penalty = 0 this swing failure (16 m short) costs more than the timeout 4.35 m short, and by
    # default more than every safe flight here by more than D
    assert J[0.0] > r.J[0] and r.J[3] > r.J[:3].max() + D


@pytest.mark.parametrize("value", [-1.0, math.inf, math.nan, True, "1"])
def test_safety_penalty_is_validated(value):
    with pytest.raises(ValueError, match=r"cost\.safety_penalty"):
        CostConfig(safety_penalty=value)


def test_timeout_penalty_is_continuous_and_increasing_in_the_remaining_error(paper):
    """The same slow flight cut at later horizons: its remaining error shrinks, and so does the penalty, linearly."""
    e0, ps = _e0(paper), 2.0
    Ts, err, pen = [], [], []
    for settle in (0.0, 5.0, 10.0, 15.0):
        sim = dataclasses.replace(DELIVERY.sim, horizon_settle=settle, penalty_scale=ps, early_stop=False)
        d = simulate(paper, HAND_SET[None], setup=dataclasses.replace(DELIVERY, sim=sim))
        t = simulate(paper, HAND_SET[None], setup=dataclasses.replace(DELIVERY, sim=sim, cost=CostConfig(kind="time")))
        assert d.status[0] == TIMEOUT
        T = d.horizon[0]
        P = d.J[0] - t.J[0] - DELIVERY.cost.weight * d.barrier[0] - d.swing_cost[0]
        assert P == pytest.approx(ps * (e0 + d.final_error[0]) * T * T / 2, rel=1e-12)
        Ts.append(T), err.append(d.final_error[0]), pen.append(P / (T * T / 2) - ps * e0)
    assert np.all(np.diff(err) < 0)  # flown longer, it gets nearer
    np.testing.assert_allclose(pen, ps * np.array(err), rtol=1e-9)  # penalty / (T^2/2) = ps (e0 + e_T): linear
    # just outside the settle radius the penalty is already above the do-nothing cost: the claim's margin
    assert ps * (e0 + DELIVERY.sim.settle_radius) > ps * e0


def test_peak_swing_term_never_decreases_and_grows_towards_the_limit(paper):
    base = DELIVERY
    r = simulate(paper, GOOD[None], setup=base, record=[0])
    tr = r.trajectories[0]
    running = np.maximum.accumulate(tr.swing_angle)
    lim, band, w = base.sim.swing_limit, base.cost.swing_band, base.cost.swing_weight
    term = np.array([w * barrier(lim - s, 0.0, band) for s in running])
    assert np.all(np.diff(term) >= 0) and term[-1] > 0  # the running J's swing part only grows
    assert r.swing_cost[0] == pytest.approx(w * barrier(lim - r.max_swing[0], 0.0, band), rel=1e-12)
    costs = []
    for gap in (0.15, 0.05, 0.01):  # the limit just above the flight's peak swing
        sim = dataclasses.replace(base.sim, swing_limit=r.max_swing[0] + gap)
        g = simulate(paper, GOOD[None], setup=dataclasses.replace(base, sim=sim))
        assert g.status[0] == REACHED
        u = gap / band
        assert g.swing_cost[0] == pytest.approx(w * (1 - u) ** 2 / u, rel=1e-9)
        costs.append(g.swing_cost[0])
    assert 0 < costs[0] < costs[1] < costs[2]


def test_pruning_under_delivery_is_exact(paper, flights):
    G, d, _ = flights
    for frac in (0.3, 0.7, 0.95, 1.0 - 1e-9):  # near 1 only flights without an end penalty or tail can be pruned
        bound = d.J * frac
        b = simulate(paper, G, setup=DELIVERY, bound=bound)
        pr = b.status == PRUNED
        assert pr.any() or frac > 0.99
        assert np.all(b.t_end[pr] <= d.t_end[pr])
        assert np.all(b.J[pr] > bound[pr]) and np.all(b.J[pr] <= d.J[pr])  # a lower bound above the bound
        np.testing.assert_array_equal(b.J[~pr], d.J[~pr])
    b = simulate(paper, G, setup=DELIVERY, bound=d.J)  # J > bound prunes: at the final value itself, none
    assert not np.any(b.status == PRUNED) and np.array_equal(b.J, d.J)


# --------------------------------------------------------------------------- horizon per scenario


def test_scenario_horizon_values(paper):
    sim, lp = DELIVERY.sim, DELIVERY.planner
    t_line = min_flight_time(_e0(paper), lp.v_max, lp.a_max)
    T = horizons([paper], DELIVERY)[0]
    assert T == math.ceil(10 * (2.0 * t_line + 10.0) - 1e-9) / 10 and T - 0.1 < 2.0 * t_line + 10.0 <= T
    assert 60.0 < T < 65.0  # the straight flight on `paper` is 26.2 s at 3 m/s, 3.36 m/s^2
    fixed = dataclasses.replace(sim, horizon_mode="fixed", horizon=47.0)
    assert horizons([paper], dataclasses.replace(DELIVERY, sim=fixed))[0] == 47.0
    far = dataclasses.replace(paper, target=np.asarray(paper.target) + np.array([40.0, 0.0, 0.0]))
    assert horizons([far], DELIVERY)[0] > T


@pytest.mark.parametrize("kw,key", [({"horizon_mode": "auto"}, "sim.horizon_mode"),
                                    ({"horizon_factor": 0.5}, "sim.horizon_factor"),
                                    ({"horizon_factor": math.inf}, "sim.horizon_factor"),
                                    ({"horizon_settle": -1.0}, "sim.horizon_settle"),
                                    ({"horizon_settle": math.nan}, "sim.horizon_settle")])
def test_horizon_settings_are_validated(kw, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        SimConfig(**kw)


def test_a_leader_without_limits_needs_a_settle_time(paper):
    sim = SimConfig(horizon_settle=0.0)
    with pytest.raises(ValueError, match="sim.horizon_settle"):
        sim.horizon_for(_e0(paper), math.inf, math.inf)
    assert SimConfig().horizon_for(_e0(paper), math.inf, math.inf) == 10.0


def test_per_scenario_horizons_in_one_batch_equal_flying_each_alone(paper):
    near = Scenario(name="near", start=np.zeros(3), target=np.array([25.0, 3.0, -6.0]),
                    obstacles=make_layout("sparse").obstacles)
    sim = dataclasses.replace(DELIVERY.sim, disturbance="gusts", gust_std=0.8)
    setup = dataclasses.replace(DELIVERY, sim=sim)
    G = np.vstack([GOOD, HAND_SET, [0.004, 0.004, 0.5, 0.3, 0.6, 0.5]])
    both = simulate([paper, near], G, setup=setup, record=[0])
    assert both.horizon[0, 0] > both.horizon[1, 0]  # each its own horizon
    for j, sc in enumerate((paper, near)):
        alone = simulate(sc, G, setup=setup, record=[0])
        assert np.all(alone.horizon == both.horizon[j])
        for f in alone.FIELDS:
            np.testing.assert_array_equal(getattr(alone, f), getattr(both, f)[j], err_msg=f)
        np.testing.assert_array_equal(alone.trajectories[0].link_pos, both.trajectories[(j, 0)].link_pos)
    to = both.status == TIMEOUT
    assert to.any()
    np.testing.assert_allclose(both.t_end[to], both.horizon[to], atol=1e-9)  # a timeout ends at its own T
