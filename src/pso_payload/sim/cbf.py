"""A discrete-time control-barrier-function filter on the leader's velocity (issue 20, ``planner.cbf``;
docs/model.md §16).

Per obstacle k and body point i of the vehicle hanging straight down to the leader point r
(body_points.hanging_point: quadrotor at r - L e3, cable, payload at r), the clearance

    h_ki(r, t) = d_k(p_i(r), t) - r_i          [m]   (signed distance minus the body's radius)

must stay above the margin m = ``planner.cbf_margin``. With g = grad d_k (unit) and the obstacle's
velocity v_k (obstacles.py: c(t) = c0 + v_k t), dh/dt = g . (v - v_k), and the condition

    g . v >= g . v_k - gamma (h - m) =: b          (gamma = ``planner.cbf_gamma`` [1/s])

is imposed on the leader's commanded velocity v (after the acceleration limit) by **sequential
projection**: v <- v + max(0, b - g . v) g for every active constraint in turn, ``CBF_PASSES`` cyclic
passes (stopping when a pass changes nothing), then the speed limit |v| <= v_max (a scaling towards 0,
which keeps every constraint with b <= 0, all of them for static obstacles). Boxes and cylinders are
convex, so d is convex in the point and h(r + dt v, t + dt) >= h(r, t) + dt g . (v - v_k): a satisfied
condition gives the discrete one, h(k + 1) - m >= (1 - gamma dt)(h(k) - m), exactly for the rigid body.
"""

from __future__ import annotations

import math

from numba import njit

from .body_points import hanging_point, n_body_points, point_radius
from .obstacles import cull_key, lower_bound, signed_distance

CBF_PASSES = 4  # cyclic projection passes over the active constraints


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def obstacle_rows(work, c, k, px, py, pz, obs, t, veh, gamma, m, horizon):
    """Obstacle k's constraint rows from row c on (one per body point of the chain hanging to (px, py, pz) whose
    h - m is within ``horizon``, while rows are left); returns the next free row."""
    o = obs[k]
    for i in range(n_body_points(veh.n)):
        qx, qy, qz = hanging_point(i, px, py, pz, veh)
        d, gx, gy, gz = signed_distance(obs, k, t, qx, qy, qz)
        h = d - point_radius(i, veh)
        if h - m > horizon or c >= work.shape[0]:
            continue
        work[c, 0] = gx
        work[c, 1] = gy
        work[c, 2] = gz
        work[c, 3] = gx * o.vx + gy * o.vy - gamma * (h - m)
        c += 1
    return c


@njit(cache=True, error_model="numpy", _nrt=False)
def collect_constraints(work, px, py, pz, obs, t, veh, lp, gamma, m):
    """Fill work[c] = (g_x, g_y, g_z, b) for every constraint g . v >= b that any velocity within v_max
    could violate (rate ``gamma`` [1/s], margin ``m`` [m]); returns their number."""
    c = 0
    for k in range(obs.shape[0]):
        o = obs[k]
        vk = math.sqrt(o.vx * o.vx + o.vy * o.vy)
        horizon = (lp.v_max + vk) / gamma  # beyond h - m > this no |v| <= v_max violates the condition
        if lower_bound(obs, k, t, px, py) - veh.body_radius - m > horizon:
            continue
        c = obstacle_rows(work, c, k, px, py, pz, obs, t, veh, gamma, m, horizon)
    return c


@njit(cache=True, error_model="numpy")
def cbf_filter(vx, vy, vz, px, py, pz, obs, t, veh, lp, work):
    """The commanded leader velocity (vx, vy, vz) [m/s] at the leader point (px, py, pz) projected onto
    the CBF constraints (module docstring) with the record's ``lp.cbf_gamma`` and ``lp.cbf_margin``,
    then limited to v_max."""
    return cbf_filter_with(vx, vy, vz, px, py, pz, obs, t, veh, lp, work, lp.cbf_gamma, lp.cbf_margin)


@njit(cache=True, error_model="numpy", _nrt=False)
def cbf_filter_with(vx, vy, vz, px, py, pz, obs, t, veh, lp, work, gamma, m):
    """:func:`cbf_filter` with the rate ``gamma`` [1/s] and margin ``m`` [m] given (a tuned particle's,
    tuned.cbf_gamma / tuned.cbf_margin)."""
    nc = collect_constraints(work, px, py, pz, obs, t, veh, lp, gamma, m)
    return project(vx, vy, vz, work, nc, lp)


@njit(cache=True, error_model="numpy")
def cbf_reach(obs, lp, gamma):
    """(v_max + the largest obstacle speed) / gamma [m]: at least every obstacle's horizon in
    :func:`collect_constraints` (the same arithmetic on the largest speed, and rounding is monotone), so an
    obstacle whose lower bound minus body radius and margin exceeds it has no constraint (the cull's test)."""
    vmax = 0.0
    for k in range(obs.shape[0]):
        o = obs[k]
        vk = math.sqrt(o.vx * o.vx + o.vy * o.vy)
        vmax = vk if vk > vmax else vmax
    return (lp.v_max + vmax) / gamma


@njit(cache=True, error_model="numpy", _nrt=False)
def collect_constraints_culled(work, px, py, pz, obs, t, veh, lp, gamma, m, key, spd, travel, reach):
    """:func:`collect_constraints` (the same rows, bitwise) with the obstacle cull of the leader point
    (obstacles.cull_key): obstacle k is skipped without computing its lower bound while ``key[k] - spd[k] t -
    travel``, less the body radius and the margin, exceeds ``reach`` (:func:`cbf_reach`, at least its horizon:
    then its exact test would skip it too); else its lower bound is computed as there and its key refreshed."""
    c = 0
    br = veh.body_radius
    for k in range(obs.shape[0]):
        if key[k] - spd[k] * t - travel - br - m > reach:
            continue
        lb = lower_bound(obs, k, t, px, py)
        key[k] = cull_key(obs, k, t, px, py, lb, spd[k], travel)
        o = obs[k]
        vk = math.sqrt(o.vx * o.vx + o.vy * o.vy)
        horizon = (lp.v_max + vk) / gamma
        if lb - br - m > horizon:
            continue
        c = obstacle_rows(work, c, k, px, py, pz, obs, t, veh, gamma, m, horizon)
    return c


@njit(cache=True, error_model="numpy", _nrt=False)
def project(vx, vy, vz, work, nc, lp):
    """The velocity projected onto the first ``nc`` constraint rows of ``work`` (CBF_PASSES cyclic passes), then
    limited to v_max (module docstring)."""
    for _ in range(CBF_PASSES):
        changed = False
        for c in range(nc):
            gx, gy, gz, b = work[c, 0], work[c, 1], work[c, 2], work[c, 3]
            slack = b - (gx * vx + gy * vy + gz * vz)
            if slack > 0.0:
                vx += slack * gx
                vy += slack * gy
                vz += slack * gz
                changed = True
        if not changed:
            break
    sp = math.sqrt(vx * vx + vy * vy + vz * vz)
    if sp > lp.v_max:
        f = lp.v_max / sp
        vx, vy, vz = vx * f, vy * f, vz * f
    return vx, vy, vz


@njit(cache=True, error_model="numpy", _nrt=False)
def cbf_filter_culled(vx, vy, vz, px, py, pz, obs, t, veh, lp, work, gamma, m, key, spd, travel, reach):
    """:func:`cbf_filter_with` (the same velocity, bitwise) with the constraints collected under the obstacle cull
    (:func:`collect_constraints_culled`)."""
    nc = collect_constraints_culled(work, px, py, pz, obs, t, veh, lp, gamma, m, key, spd, travel, reach)
    return project(vx, vy, vz, work, nc, lp)


def work_rows(n_obstacles: int, n_links: int) -> int:
    """Rows of the constraint work array: one per obstacle and body point."""
    return max(1, n_obstacles * (1 + 2 * n_links))
