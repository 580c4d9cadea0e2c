"""The planner options of issue 20 around the paper's leader (docs/model.md §16): the field
(paper's point or whole body), the leader step (with or without the CBF filter) and the reference
(unshaped or ZV-shaped). Each one the paper's own code path when its option is off (bitwise).
"""

from __future__ import annotations

import math

from numba import njit

from .cbf import cbf_filter_with
from .leader import commanded_velocity, iapf_force_culled, leader_step, move
from .shaper import shape
from .whole_body import whole_body_force


@njit(cache=True, error_model="numpy")
def field(qx, qy, qz, target, gains, obs, t, lp, s, veh, key, spd, travel):
    """IAPF force [m/s^2] at the evaluation point q: eqs (14)-(18) at q, or with whole-body repulsion
    (``lp.whole_body``: the vehicle's bodies from its state with ``lp.feedback`` = vehicle, else the
    chain hanging to q). The paper's field runs with the obstacle cull (key, spd, travel:
    leader.iapf_force_culled, bitwise iapf_force)."""
    if lp.whole_body:
        return whole_body_force(qx, qy, qz, target[0], target[1], target[2], gains, obs, t, lp, s, veh,
                                lp.feedback == 1)
    return iapf_force_culled(qx, qy, qz, target[0], target[1], target[2], gains, obs, t, lp, key, spd, travel)


@njit(cache=True, error_model="numpy")
def step(lead, F, lp, dt, obs, t, veh, work):
    """One leader step: leader.leader_step, or (``lp.cbf``) the same with the commanded velocity passed
    through the CBF filter (cbf.cbf_filter) before the position update. Returns the effective acceleration."""
    return step_with(lead, F, lp, dt, obs, t, veh, work, lp.cbf_gamma, lp.cbf_margin)


@njit(cache=True, error_model="numpy")
def step_with(lead, F, lp, dt, obs, t, veh, work, gamma, margin):
    """:func:`step` with the CBF rate ``gamma`` [1/s] and margin ``margin`` [m] given (the flight's own,
    tuned.cbf_gamma / tuned.cbf_margin: a tuned particle's or the record's)."""
    if not lp.cbf:
        return leader_step(lead, F, lp, dt)
    vx, vy, vz = commanded_velocity(lead, F, lp, dt)
    vx, vy, vz = cbf_filter_with(vx, vy, vz, lead[0], lead[1], lead[2], obs, t, veh, lp, work, gamma, margin)
    return move(lead, vx, vy, vz, dt)


@njit(cache=True, error_model="numpy")
def reference(ref, hist, init, k, lp, veh, dt):
    """The controller's reference (position, velocity, acceleration in ``ref`` (9,)): as it is, or ZV-shaped
    at the vehicle's first pendulum mode (``lp.shaper`` = zv: delay pi / swing_omega)."""
    if lp.shaper == 1:
        shape(hist, k, ref, init, math.pi / (veh.swing_omega * dt))
    return ref
