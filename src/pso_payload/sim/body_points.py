"""The vehicle's bodies as points with radii, for the planner options of issue 20 (docs/model.md §16).

Point i of ``n_body_points(n) = 1 + 2n``: 0 the quadrotor (radius ``veh.body_radius``), then per link j
its midpoint (radius 0, the cable) and its lower end (radius 0, or ``veh.payload_radius`` for the last
link, the payload). Two placements:

* ``vehicle_point``: the vehicle's actual state s (quadrotor x, link directions q_j: end_j = x + sum l_i q_i);
* ``hanging_point``: the chain hanging straight down (e3, z down) from the quadrotor at r - L e3 above a
  payload point r (the leader's rigid vehicle: quadrotor at r - L e3, payload at r).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def n_body_points(n):
    """Number of body points of a vehicle with n links: the quadrotor, each link's midpoint and end."""
    return 1 + 2 * n


@njit(cache=True, error_model="numpy")
def _link_and_fraction(i):
    """Body point i >= 1 -> (link index j, fraction along link j: 0.5 midpoint, 1.0 lower end)."""
    j = (i - 1) // 2
    return j, 0.5 if (i - 1) % 2 == 0 else 1.0


@njit(cache=True, error_model="numpy")
def point_radius(i, veh):
    """Radius [m] of body point i: quadrotor sphere, payload sphere, 0 along the cable."""
    if i == 0:
        return veh.body_radius
    j, f = _link_and_fraction(i)
    if j == veh.n - 1 and f == 1.0:
        return veh.payload_radius
    return 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def vehicle_point(i, s, veh):
    """Body point i [m] of the vehicle's state s (plant.slices layout)."""
    x, y, z = s[0], s[1], s[2]
    if i == 0:
        return x, y, z
    j, f = _link_and_fraction(i)
    lengths = veh.link_lengths
    for m in range(j):
        x += lengths[m] * s[6 + 3 * m]
        y += lengths[m] * s[7 + 3 * m]
        z += lengths[m] * s[8 + 3 * m]
    lf = f * lengths[j]
    return x + lf * s[6 + 3 * j], y + lf * s[7 + 3 * j], z + lf * s[8 + 3 * j]


@njit(cache=True, error_model="numpy", _nrt=False)
def hanging_point(i, px, py, pz, veh):
    """Body point i [m] of the chain hanging straight down to the payload point (px, py, pz)."""
    top = pz - veh.cable_length
    if i == 0:
        return px, py, top
    j, f = _link_and_fraction(i)
    lengths = veh.link_lengths
    below = 0.0
    for m in range(j):
        below += lengths[m]
    return px, py, top + below + f * lengths[j]
