"""The safety-aware benchmark (docs/model.md, safety): margin, clearance barrier, swing limit, ground,
statuses, the vehicle-feedback planner, the leader's limits from the vehicle and the speed floor of J."""

import dataclasses
import math

import numpy as np
import pytest

from pso_payload.sim.closed_loop import Setup, simulate
from pso_payload.sim.cost import CostConfig
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.leader import LeaderParams
from pso_payload.sim.limits import leader_acceleration_limit, speed_floor_J, straight_line_profile, travelled
from pso_payload.sim.obstacles import Obstacles
from pso_payload.sim.plant import VehicleParams, hanging_state
from pso_payload.sim.position_control import PositionControlParams
from pso_payload.sim.presets import paper_literal
from pso_payload.sim.scenario import Scenario
from pso_payload.sim.sim_config import SimConfig
from pso_payload.sim.statuses import COLLISION, REACHED, SWING, TIMEOUT
from pso_payload.sim.steps import advance_leader, barrier

GOOD = np.array([0.006, 0.046, 0.936, 0.229, 0.995, 0.652])  # flies `paper` with the defaults
THROUGH = np.array([0.926, 0.937, 0.838, 0.445, 0.85, 0.73])  # a route through the field, near the margin


@pytest.fixture(scope="module")
def paper():
    return make_layout("paper")


def test_defaults_are_the_safety_aware_benchmark():
    s = Setup()
    assert s.sim.collision_margin == 0.5 and s.sim.swing_limit == 0.7 and s.sim.ground
    assert s.cost == CostConfig(kind="delivery", band=1.0, swing_band=0.2, weight=300.0, swing_weight=1000.0)
    assert (s.sim.horizon_mode, s.sim.horizon_factor, s.sim.horizon_settle) == ("scenario", 2.0, 10.0)
    assert s.planner.feedback == "vehicle" and s.planner.v_max == 3.0
    lit = paper_literal()
    assert (lit.sim.collision_margin, lit.sim.swing_limit, lit.sim.ground, lit.cost.kind) == (0.0, math.inf, False,
                                                                                               "time")
    assert (lit.sim.horizon_mode, lit.sim.horizon) == ("fixed", 80.0)
    assert (lit.planner.v_max, lit.planner.a_max, lit.planner.feedback) == (2.0, 2.0, "leader")


def test_leader_acceleration_limit_is_derived_from_the_vehicle():
    a = leader_acceleration_limit(VehicleParams(), PositionControlParams())
    assert a == pytest.approx(0.5 * 9.81 * math.tan(0.6))  # tilt-limited: g tan(0.6 rad), half of it
    assert LeaderParams().a_max == pytest.approx(a, abs=0.01)
    # a weak vehicle is thrust-limited instead
    weak = leader_acceleration_limit(VehicleParams(max_thrust_to_weight=1.1), PositionControlParams())
    assert weak == pytest.approx(0.5 * 9.81 * 0.1)  # climb: (1.1 - 1) g


def test_speed_floor_of_J_analytic_cases():
    D, v = 75.0, 3.0
    # no acceleration limit: e = D - v t until D / v, J = D^3 / (6 v^2)
    assert speed_floor_J(D, v, 1e9, 80.0, dt=1e-4) == pytest.approx(D**3 / (6 * v * v), rel=1e-4)
    ta, tc, tf = straight_line_profile(D, v, 2.0)
    assert (ta, tf) == (1.5, 2 * 1.5 + (D - 2.0 * 1.5**2) / v)
    t = np.linspace(0, tf + 1, 2001)
    s = travelled(t, D, v, 2.0)
    assert s[0] == 0 and s[-1] == D and np.all(np.diff(s) >= -1e-12)
    assert np.all(np.diff(s) / np.diff(t) <= v + 1e-9)
    assert speed_floor_J(D, v, 2.0, 80.0) > D**3 / (6 * v * v)  # accelerating costs time
    short = straight_line_profile(1.0, 3.0, 2.0)  # triangular: v_max never reached
    assert short[1] == 0 and short[2] == pytest.approx(2 * math.sqrt(0.5))
    assert speed_floor_J(D, math.inf, math.inf, 80.0) == 0.0


def test_margin_makes_a_grazing_flight_a_collision(paper):
    base = Setup()
    res = simulate(paper, THROUGH[None], setup=dataclasses.replace(base, sim=dataclasses.replace(base.sim,
                                                                                                collision_margin=0.0)))
    c = res.min_clearance[0]
    assert res.status[0] == REACHED and 0 < c < 0.6
    for margin, status in ((c - 0.01, REACHED), (c + 0.01, COLLISION)):
        r = simulate(paper, THROUGH[None], setup=dataclasses.replace(base, sim=dataclasses.replace(
            base.sim, collision_margin=margin)))
        assert r.status[0] == status, margin


def test_barrier_shape():
    m, band = 0.5, 1.0
    assert barrier(2.0, m, band) == 0 and barrier(m + band, m, band) == 0
    assert barrier(m + 0.5, m, band) == pytest.approx(0.5)  # u = 0.5: (1 - u)^2 / u
    assert barrier(m + 0.1, m, band) == pytest.approx(8.1)
    us = np.linspace(0.001, 0.999, 500)
    b = np.array([barrier(m + u * band, m, band) for u in us])
    assert np.all(np.diff(b) < 0)  # the closer to the margin, the higher
    np.testing.assert_allclose(b, (1 - us) ** 2 / us, rtol=1e-12)
    assert barrier(m, m, band) == pytest.approx(1e6, rel=1e-5) == barrier(0.1, m, band)  # floored at u = 1e-6
    # smooth at the edge of the band: b and its slope vanish at u = 1
    assert barrier(m + band * (1 - 1e-4), m, band) < 1e-7


def test_safe_cost_is_J_plus_the_weighted_barrier_integral(paper):
    res = {}
    for kind, w in (("time", 300.0), ("safe", 300.0), ("safe", 3000.0), ("safe", 0.0)):
        r = simulate(paper, np.stack([GOOD, THROUGH]), setup=Setup(cost=CostConfig(kind=kind, weight=w)))
        res[kind, w] = r
    t, s1, s3, s0 = res["time", 300.0], res["safe", 300.0], res["safe", 3000.0], res["safe", 0.0]
    assert np.all(t.barrier == 0) and np.all(s1.barrier > 0)
    np.testing.assert_array_equal(s1.barrier, s3.barrier)  # the flight does not depend on the weight
    np.testing.assert_allclose(s1.J - 300.0 * s1.barrier, t.J, rtol=1e-12)
    np.testing.assert_allclose(s3.J - 3000.0 * s3.barrier, t.J, rtol=1e-12)
    np.testing.assert_allclose(s0.J, t.J, rtol=1e-12)
    assert s1.barrier[1] > s1.barrier[0]  # the route through the field spends longer near obstacles


def test_swing_barrier_grows_towards_the_swing_limit(paper):
    """The swing limit is a cliff (a failure beyond it); the safe cost's swing barrier keeps optima off it."""
    base = Setup(cost=CostConfig(kind="safe"))
    wide = simulate(paper, GOOD[None], setup=dataclasses.replace(base, cost=dataclasses.replace(base.cost, band=1e-3)))
    swing = wide.max_swing[0]
    Bs = []
    for gap in (0.15, 0.05, 0.01):  # the limit just above the flight's largest swing
        sim = dataclasses.replace(base.sim, swing_limit=swing + gap)
        r = simulate(paper, GOOD[None], setup=dataclasses.replace(base, sim=sim, cost=dataclasses.replace(
            base.cost, band=1e-3)))
        assert r.status[0] == REACHED
        Bs.append(r.barrier[0])
    assert 0 < Bs[0] < Bs[1] < Bs[2]  # the closer the limit, the higher the barrier


def test_swing_limit_fails_a_flight(paper):
    base = Setup()
    ok = simulate(paper, GOOD[None], setup=base)
    assert ok.status[0] == REACHED and ok.max_swing[0] < base.sim.swing_limit
    tight = dataclasses.replace(base, sim=dataclasses.replace(base.sim, swing_limit=0.5 * ok.max_swing[0]))
    r = simulate(paper, GOOD[None], setup=tight)
    assert r.status[0] == SWING and r.t_end[0] < ok.t_end[0]
    assert r.J[0] > ok.J[0]  # a failure is penalised


def test_ground_is_a_surface_the_vehicle_must_not_cross():
    sc = Scenario("flat", np.zeros(3), np.array([20.0, 0.0, -5.0]), Obstacles.empty())
    v = VehicleParams()
    sunk = hanging_state(v, np.array([0.0, 0.0, -0.7]))  # the payload 5 cm below the ground
    low = dataclasses.replace(sc, initial_state=sunk)
    g = np.array([[0.1, 0.1, 0.1, 0.3, 0.3, 0.3]])
    assert simulate(sc, g).status[0] == REACHED  # resting on the ground at the start is fine
    assert simulate(low, g).status[0] == COLLISION
    no_ground = Setup(sim=dataclasses.replace(SimConfig(), ground=False))
    assert simulate(low, g, setup=no_ground).status[0] != COLLISION


def test_timeout_is_not_a_failure(paper):
    """Under cost=safe (and time); under delivery it is: tests/sim/test_delivery.py."""
    base = Setup(cost=CostConfig(kind="safe"))
    short = dataclasses.replace(base, sim=dataclasses.replace(base.sim, horizon_mode="fixed", horizon=20.0))
    r = simulate(paper, GOOD[None], setup=short)
    assert r.status[0] == TIMEOUT and r.final_error[0] > base.sim.settle_radius and np.isnan(r.settling_time[0])
    literal = simulate(paper, GOOD[None], setup=dataclasses.replace(short, cost=CostConfig(kind="time")))
    e0 = np.linalg.norm(paper.target - paper.start)
    assert literal.J[0] < e0 * 20.0**2 / 2  # no failure penalty (which alone is the do-nothing cost)


def test_vehicle_feedback_planner_sees_a_displaced_vehicle():
    obs = Obstacles.box((10.0, 0.0), (1.0, 1.0)).packed()
    target = np.array([20.0, 0.0, -5.0])
    gains = np.array([0.5, 0.5, 0.5, 0.2, 0.2, 0.2])
    v = VehicleParams()
    L = v.cable_length

    def force(feedback, vehicle_at):
        lp = LeaderParams(feedback=feedback).record()
        lead = np.array([5.0, 0.0, -5.0, 0.0, 0.0, 0.0])
        s = hanging_state(v, np.asarray(vehicle_at, float) - np.array([0, 0, L]))
        F = np.zeros(3)
        K = obs.shape[0]  # the cull's keys at -inf: the exact field; no CBF rows, no shaper history
        advance_leader(lead, F, gains, obs, 0.0, target, lp, 0.01, s, v.record(), 0, np.zeros((0, 4)),
                       np.zeros((0, 9)), np.zeros(9), np.zeros(9), np.full(K, -np.inf), np.zeros(K), 0.0,
                       np.full(K, -np.inf), 0.0, 0.0)
        return F.copy()

    at_leader, displaced = [5.0, 0.0, -5.0], [7.5, 0.8, -5.0]
    np.testing.assert_array_equal(force("leader", at_leader), force("leader", displaced))
    F_same, F_disp = force("vehicle", at_leader), force("vehicle", displaced)
    np.testing.assert_allclose(F_same, force("leader", at_leader), rtol=1e-12)  # same point, same field
    assert not np.allclose(F_same, F_disp)
    # at the displaced payload estimate: repulsion from the box face at x = 9 is stronger (1.5 m away, not
    # 4 m), and the attraction -k_ty (0.8 - 0) pulls back sideways (the goal-distance term, eq 18, adds to it)
    assert F_disp[0] < F_same[0]
    assert F_disp[1] <= -0.2 * 0.8 and F_same[1] == 0.0


def test_recording_is_bounded():
    sc = Scenario("flat", np.zeros(3), np.array([20.0, 0.0, -5.0]), Obstacles.empty())
    sim = dataclasses.replace(SimConfig(), early_stop=False, horizon_mode="fixed", horizon=200.0, max_record_rows=500)
    r = simulate(sc, np.array([[0.1, 0.1, 0.1, 0.3, 0.3, 0.3]]), setup=Setup(sim=sim), record=[0])
    tr = r.trajectories[0]
    assert len(tr.t) <= 500 and tr.t[-1] > 190.0
    assert sim.record_stride == 41  # ceil(20001 / 500)
