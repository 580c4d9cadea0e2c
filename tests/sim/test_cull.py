"""The obstacle cull (obstacles.cull_key, docs/model.md §15) skips only obstacles the exact loops skip: along
random walks past static and moving obstacles, steps.clearance_culled equals steps.clearance,
leader.iapf_force_culled equals leader.iapf_force, and the planner options' culls (whole-body field, CBF
constraints) equal their exact loops, bitwise at every step, and the cull does skip."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from pso_payload.sim.cbf import cbf_reach, collect_constraints, collect_constraints_culled
from pso_payload.sim.obstacles import cull_speeds
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.leader import LeaderParams, iapf_force, iapf_force_culled
from pso_payload.sim.plant import VehicleParams, hanging_state
from pso_payload.sim.steps import clearance, clearance_culled
from pso_payload.sim.whole_body import whole_body_force, whole_body_force_culled


@njit
def _walk(obs, s0, steps, dt, vel, veh, lp, gains, target, cutoff0, broad):
    """Moves the vehicle state s along ``vel`` (steps, 3) and compares culled with exact values each step;
    returns (mismatches, exact lower-bound evaluations, culled ones)."""
    K = obs.shape[0]
    spd = cull_speeds(obs)
    kq = np.full(K, -np.inf)
    kf = np.full(K, -np.inf)
    s = s0.copy()
    travel = 0.0
    bad = 0
    exact = 0
    culled = 0
    clear = cutoff0
    for k in range(steps):
        t = k * dt
        if k > 0:
            dx = vel[k, 0] * dt
            dy = vel[k, 1] * dt
            s[0] += dx
            s[1] += dy
            s[2] += vel[k, 2] * dt
            travel += abs(dx) + abs(dy)
        cut = max(clear, 1.5)
        d0 = clearance(obs, t, s, veh, cut, broad)
        d1 = clearance_culled(obs, t, s, veh, cut, broad, kq, spd, travel)
        clear = min(clear, d0)
        f0 = iapf_force(s[0], s[1], s[2], target[0], target[1], target[2], gains, obs, t, lp)
        f1 = iapf_force_culled(s[0], s[1], s[2], target[0], target[1], target[2], gains, obs, t, lp, kf, spd, travel)
        if d0 != d1 or f0[0] != f1[0] or f0[1] != f1[1] or f0[2] != f1[2]:
            bad += 1
        for j in range(K):
            if kf[j] - spd[j] * t - travel > lp.rho0:
                culled += 1
            else:
                exact += 1
    return bad, exact, culled


@pytest.mark.parametrize("layout", ["paper", "dense"])
def test_culled_clearance_and_field_equal_the_exact_ones(layout):
    sc = make_layout(layout)
    obs = sc.obstacles.packed()
    veh = VehicleParams()
    rng = np.random.default_rng(3)
    steps, dt = 4000, 0.01
    # a wandering vehicle: a smooth random velocity of a few m/s, the quadrotor 0.3-3 m above obstacle tops
    vel = np.cumsum(rng.normal(0.0, 0.3, (steps, 3)), axis=0)
    vel = 3.0 * vel / np.maximum(1.0, np.linalg.norm(vel, axis=1, keepdims=True))
    vel[:, 2] *= 0.1
    total = 0
    for start in (sc.start, 0.5 * (np.asarray(sc.start) + np.asarray(sc.target))):
        s0 = hanging_state(veh, np.asarray(start, float) - np.array([0.0, 0.0, veh.cable_length]))
        bad, exact, culled = _walk(obs, s0, steps, dt, vel, veh.record(), LeaderParams().record(),
                                   np.array([0.5, 0.5, 0.5, 0.1, 0.1, 0.1]), np.asarray(sc.target, float), 10.0,
                                   2.25)
        assert bad == 0
        assert culled > exact  # most far obstacles are culled, not evaluated
        total += exact
    assert total > 0


@njit
def _walk_planner(obs, s0, lead0, steps, dt, vel, veh, lp, gains, target, gamma, margin, on_vehicle):
    """The planner options' culls along a random walk of the vehicle (state s) and of the leader point (moving with
    ``vel`` reversed in x, so the two points part and meet): whole_body_force_culled against whole_body_force at the
    field's point, collect_constraints_culled against collect_constraints at the leader point (the same count and
    rows); returns (mismatches, obstacles culled by either, obstacles tested exactly)."""
    K = obs.shape[0]
    spd = cull_speeds(obs)
    kf = np.full(K, -np.inf)
    kc = np.full(K, -np.inf)
    reach = cbf_reach(obs, lp, gamma)
    rows = max(1, K * (1 + 2 * veh.n))
    w0 = np.zeros((rows, 4))
    w1 = np.zeros((rows, 4))
    s = s0.copy()
    lead = lead0.copy()
    travel_f = 0.0
    travel_c = 0.0
    bad = 0
    culled = 0
    exact = 0
    far = lp.rho0 + veh.cable_length + veh.body_radius
    for k in range(steps):
        t = k * dt
        if k > 0:
            dx, dy = vel[k, 0] * dt, vel[k, 1] * dt
            s[0] += dx
            s[1] += dy
            s[2] += vel[k, 2] * dt
            lead[0] -= dx
            lead[1] += dy
            travel_c += abs(dx) + abs(dy)
            travel_f += abs(dx) + abs(dy)
        qx, qy, qz = (s[0], s[1], s[2] + veh.cable_length) if on_vehicle else (lead[0], lead[1], lead[2])
        f0 = whole_body_force(qx, qy, qz, target[0], target[1], target[2], gains, obs, t, lp, s, veh, on_vehicle)
        f1 = whole_body_force_culled(qx, qy, qz, target[0], target[1], target[2], gains, obs, t, lp, s, veh,
                                     on_vehicle, kf, spd, travel_f)
        if f0[0] != f1[0] or f0[1] != f1[1] or f0[2] != f1[2]:
            bad += 1
        n0 = collect_constraints(w0, lead[0], lead[1], lead[2], obs, t, veh, lp, gamma, margin)
        n1 = collect_constraints_culled(w1, lead[0], lead[1], lead[2], obs, t, veh, lp, gamma, margin, kc, spd,
                                        travel_c, reach)
        if n0 != n1:
            bad += 1
        else:
            for c in range(n0):
                for r in range(4):
                    if w0[c, r] != w1[c, r]:
                        bad += 1
        for j in range(K):
            if kf[j] - spd[j] * t - travel_f > far:
                culled += 1
            else:
                exact += 1
            if kc[j] - spd[j] * t - travel_c - veh.body_radius - margin > reach:
                culled += 1
            else:
                exact += 1
    return bad, culled, exact


@pytest.mark.parametrize("layout", ["paper", "dense"])
@pytest.mark.parametrize("feedback", ["vehicle", "leader"])
def test_culled_planner_options_equal_the_exact_ones(layout, feedback):
    """whole_body.whole_body_force_culled and cbf.collect_constraints_culled give bitwise the exact loops' force and
    constraint rows at every step of random walks past the layout's static and moving obstacles, and the culls skip."""
    sc = make_layout(layout)
    obs = sc.obstacles.packed()
    veh = VehicleParams()
    lp = LeaderParams(whole_body=True, cbf=True, feedback=feedback)
    rng = np.random.default_rng(5)
    steps, dt = 3000, 0.01
    vel = np.cumsum(rng.normal(0.0, 0.3, (steps, 3)), axis=0)
    vel = 3.0 * vel / np.maximum(1.0, np.linalg.norm(vel, axis=1, keepdims=True))
    vel[:, 2] *= 0.1
    for start, gamma, margin in ((sc.start, 1.0, 0.8), (0.5 * (np.asarray(sc.start) + np.asarray(sc.target)), 4.0,
                                                       0.3)):
        st = np.asarray(start, float)
        s0 = hanging_state(veh, st - np.array([0.0, 0.0, veh.cable_length]))
        lead0 = np.concatenate([st, np.zeros(3)])
        bad, culled, exact = _walk_planner(obs, s0, lead0, steps, dt, vel, veh.record(), lp.record(),
                                           np.array([0.5, 0.5, 0.5, 0.1, 0.1, 0.1]), np.asarray(sc.target, float),
                                           gamma, margin, feedback == "vehicle")
        assert bad == 0
        assert culled > exact > 0
