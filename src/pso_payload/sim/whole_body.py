"""Whole-body clearance in the IAPF field (issue 20, ``planner.whole_body``; docs/model.md §16).

The repulsion of eqs (15)-(18) with rho, per obstacle k, the **most critical** body clearance instead
of the payload point's distance:

    rho_k = min_i (d_k(p_i) - r_i),   grad rho_k = grad d_k at the minimising point p_i

over the body points p_i with radii r_i (body_points.py: quadrotor, cable midpoints and link ends,
payload). The bodies translate with the evaluation point, so d rho_k / d r = grad d_k(p_i). The
goal-distance factor rho_g = |r - r_t| and the attraction stay at the evaluation point r (the payload).
"""

from __future__ import annotations

import math

from numba import njit

from .body_points import hanging_point, n_body_points, point_radius, vehicle_point
from .leader import repulsion_coefficients
from .obstacles import cull_key, lower_bound, signed_distance


@njit(cache=True, error_model="numpy", _nrt=False)
def critical_clearance(obs, k, t, s, veh, rx, ry, rz, on_vehicle):
    """(rho [m], grad) of obstacle k: the smallest d - r over the body points (the vehicle's state s if
    ``on_vehicle``, else the chain hanging to the payload point (rx, ry, rz))."""
    best, bx, by, bz = math.inf, 0.0, 0.0, 0.0
    for i in range(n_body_points(veh.n)):
        if on_vehicle:
            px, py, pz = vehicle_point(i, s, veh)
        else:
            px, py, pz = hanging_point(i, rx, ry, rz, veh)
        d, gx, gy, gz = signed_distance(obs, k, t, px, py, pz)
        d -= point_radius(i, veh)
        if d < best:
            best, bx, by, bz = d, gx, gy, gz
    return best, bx, by, bz


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def repulsion(obs, k, t, s, veh, px, py, pz, on_vehicle, rg, ex, ey, ez, lp):
    """(whether obstacle k repels, its repulsion without k_m) at the evaluation point: eqs (16)-(18) with its
    critical clearance (:func:`critical_clearance`), none beyond rho_0."""
    d, gx, gy, gz = critical_clearance(obs, k, t, s, veh, px, py, pz, on_vehicle)
    if d > lp.rho0:
        return False, 0.0, 0.0, 0.0
    c1, c2 = repulsion_coefficients(d, rg, lp)
    return True, c1 * gx - c2 * ex, c1 * gy - c2 * ey, c1 * gz - c2 * ez


@njit(cache=True, error_model="numpy", _nrt=False)
def whole_body_force(px, py, pz, tx, ty, tz, gains, obs, t, lp, s, veh, on_vehicle):
    """IAPF force [m/s^2] at the evaluation point (px, py, pz) with whole-body repulsion (module docstring)."""
    rho0 = lp.rho0
    ex = px - tx
    ey = py - ty
    ez = pz - tz
    rg = math.sqrt(ex * ex + ey * ey + ez * ez)
    reach = rho0 + veh.cable_length + veh.body_radius  # no body point is farther than this from the cull centre
    cx, cy = (s[0], s[1]) if on_vehicle else (px, py)
    rx = 0.0
    ry = 0.0
    rz = 0.0
    for k in range(obs.shape[0]):
        if lower_bound(obs, k, t, cx, cy) > reach:
            continue
        hit, fx, fy, fz = repulsion(obs, k, t, s, veh, px, py, pz, on_vehicle, rg, ex, ey, ez, lp)
        if hit:
            rx += fx
            ry += fy
            rz += fz
    return gains[0] * rx - gains[3] * ex, gains[1] * ry - gains[4] * ey, gains[2] * rz - gains[5] * ez


@njit(cache=True, error_model="numpy", _nrt=False)
def whole_body_force_culled(px, py, pz, tx, ty, tz, gains, obs, t, lp, s, veh, on_vehicle, key, spd, travel):
    """:func:`whole_body_force` (the same force, bitwise) with the obstacle cull of its centre (obstacles.cull_key;
    the centre is the field's point in x-y, so the kernels pass the field's keys): obstacle k is skipped without
    computing its lower bound while ``key[k] - spd[k] t - travel`` > the reach; else its lower bound is computed as
    there and its key refreshed."""
    rho0 = lp.rho0
    ex = px - tx
    ey = py - ty
    ez = pz - tz
    rg = math.sqrt(ex * ex + ey * ey + ez * ez)
    reach = rho0 + veh.cable_length + veh.body_radius
    cx, cy = (s[0], s[1]) if on_vehicle else (px, py)
    rx = 0.0
    ry = 0.0
    rz = 0.0
    for k in range(obs.shape[0]):
        if key[k] - spd[k] * t - travel > reach:
            continue
        lb = lower_bound(obs, k, t, cx, cy)
        key[k] = cull_key(obs, k, t, cx, cy, lb, spd[k], travel)
        if lb > reach:
            continue
        hit, fx, fy, fz = repulsion(obs, k, t, s, veh, px, py, pz, on_vehicle, rg, ex, ey, ez, lp)
        if hit:
            rx += fx
            ry += fy
            rz += fz
    return gains[0] * rx - gains[3] * ex, gains[1] * ry - gains[4] * ey, gains[2] * rz - gains[5] * ez
