"""The obstacle cull (obstacles.cull_key, docs/model.md §15) skips only obstacles the exact loops skip: along
random walks past static and moving obstacles, steps.clearance_culled equals steps.clearance and
leader.iapf_force_culled equals leader.iapf_force bitwise at every step, and the cull does skip."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from pso_payload.sim.obstacles import cull_speeds
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.leader import LeaderParams, iapf_force, iapf_force_culled
from pso_payload.sim.plant import VehicleParams, hanging_state
from pso_payload.sim.steps import clearance, clearance_culled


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
