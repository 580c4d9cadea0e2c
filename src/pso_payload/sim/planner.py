"""The planner options of issue 20 around the paper's leader (docs/model.md §16): the field
(paper's point or whole body), the leader step (with or without the CBF filter) and the reference
(unshaped or ZV-shaped). Each one the paper's own code path when its option is off (bitwise).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .cbf import cbf_filter_culled, cbf_reach
from .leader import commanded_velocity, iapf_force_culled, leader_step, move
from .obstacles import cull_speeds
from .shaper import shape
from .whole_body import whole_body_force_culled


@njit(cache=True, error_model="numpy", _nrt=False)
def field(qx, qy, qz, target, gains, obs, t, lp, s, veh, key, spd, travel):
    """IAPF force [m/s^2] at the evaluation point q: eqs (14)-(18) at q, or with whole-body repulsion
    (``lp.whole_body``: the vehicle's bodies from its state with ``lp.feedback`` = vehicle, else the
    chain hanging to q). Both run with the obstacle cull of q's x-y (key, spd, travel: leader.iapf_force_culled,
    bitwise iapf_force; whole_body.whole_body_force_culled, bitwise whole_body_force)."""
    if lp.whole_body:
        return whole_body_force_culled(qx, qy, qz, target[0], target[1], target[2], gains, obs, t, lp, s, veh,
                                       lp.feedback == 1, key, spd, travel)
    return iapf_force_culled(qx, qy, qz, target[0], target[1], target[2], gains, obs, t, lp, key, spd, travel)


@njit(cache=True, error_model="numpy")
def step(lead, F, lp, dt, obs, t, veh, work):
    """One leader step: leader.leader_step, or (``lp.cbf``) the same with the commanded velocity passed
    through the CBF filter (cbf.cbf_filter) before the position update. Returns the effective acceleration.
    (A step on its own: the cull starts afresh, so every obstacle is tested exactly.)"""
    K = obs.shape[0]
    return step_with(lead, F, lp, dt, obs, t, veh, work, lp.cbf_gamma, lp.cbf_margin, np.full(K, -np.inf),
                     cull_speeds(obs), 0.0, cbf_reach(obs, lp, lp.cbf_gamma))


@njit(cache=True, error_model="numpy", _nrt=False)
def step_with(lead, F, lp, dt, obs, t, veh, work, gamma, margin, key, spd, travel, reach):
    """:func:`step` with the CBF rate ``gamma`` [1/s] and margin ``margin`` [m] given (the flight's own,
    tuned.cbf_gamma / tuned.cbf_margin: a tuned particle's or the record's), and the obstacle cull of the leader
    point (``key``, ``spd``, ``travel``; ``reach`` = cbf.cbf_reach of the flight: cbf.cbf_filter_culled, bitwise
    cbf.cbf_filter_with)."""
    if not lp.cbf:
        return leader_step(lead, F, lp, dt)
    vx, vy, vz = commanded_velocity(lead, F, lp, dt)
    vx, vy, vz = cbf_filter_culled(vx, vy, vz, lead[0], lead[1], lead[2], obs, t, veh, lp, work, gamma, margin, key,
                                   spd, travel, reach)
    return move(lead, vx, vy, vz, dt)


@njit(cache=True, error_model="numpy", _nrt=False)
def reference(ref, hist, init, k, lp, veh, dt):
    """The controller's reference (position, velocity, acceleration in ``ref`` (9,)): as it is, or ZV-shaped
    at the vehicle's first pendulum mode (``lp.shaper`` = zv: delay pi / swing_omega)."""
    if lp.shaper == 1:
        shape(hist, k, ref, init, math.pi / (veh.swing_omega * dt))
    return ref
