"""What the vehicle can do, and the part of J that no gain can remove (docs/model.md, leader limits).

* :func:`vehicle_acceleration_limit`: the largest horizontal acceleration the vehicle holds at
  its tilt limit without losing height, g tan(max_tilt) (thrust-limited if f_max is smaller),
  and the largest climb acceleration (f_max / M_T - g) [m/s^2].
* :func:`leader_acceleration_limit`: the leader's default a_max, a stated fraction of the
  smaller of the two, so the position controller keeps authority to track and to damp the swing.
* :func:`min_flight_time`: the time of that profile, which the scenario horizon is built on
  (sim_config.SimConfig.horizon_for).
* :func:`speed_floor_J`: J = int t |e| dt of an ideal payload that flies the straight line at the
  leader's limits (accelerate at a_max to v_max, cruise, brake at a_max to stop at the target):
  the time-optimal profile under those limits, so a lower bound on J for the straight route; the
  share J_floor / J of an optimum is the part of J fixed by the limits, not by the gains.
"""

from __future__ import annotations

import math

import numpy as np

AUTHORITY_FRACTION = 0.5  # the leader may use this share of the vehicle's acceleration


def vehicle_acceleration_limit(vehicle, position) -> tuple[float, float]:
    """(horizontal, climb) acceleration limits [m/s^2] of the vehicle with its thrust and tilt limits."""
    g, T = vehicle.g, vehicle.max_thrust_to_weight
    horizontal = min(g * math.tan(position.max_tilt), g * math.sqrt(max(T * T - 1.0, 0.0)))
    climb = (T - 1.0) * g
    return horizontal, climb


def leader_acceleration_limit(vehicle, position, fraction: float = AUTHORITY_FRACTION) -> float:
    """The leader's acceleration limit a_max [m/s^2]: ``fraction`` of the vehicle's smaller limit."""
    return fraction * min(vehicle_acceleration_limit(vehicle, position))


def min_flight_time(distance: float, v_max: float, a_max: float) -> float:
    """Shortest rest-to-rest time [s] over ``distance`` [m] at speed limit v_max and acceleration limit a_max
    (straight_line_profile's total; either limit may be inf)."""
    if distance <= 0 or (math.isinf(v_max) and math.isinf(a_max)):
        return 0.0
    if math.isinf(a_max):
        return distance / v_max
    if math.isinf(v_max) or distance <= v_max * v_max / a_max:  # never reaches v_max
        return 2.0 * math.sqrt(distance / a_max)
    return distance / v_max + v_max / a_max


def straight_line_profile(distance: float, v_max: float, a_max: float) -> tuple[float, float, float]:
    """(accelerate, cruise, total) times [s] of the time-optimal rest-to-rest flight over ``distance``."""
    if distance <= 0:
        return 0.0, 0.0, 0.0
    ta = v_max / a_max
    if a_max * ta * ta >= distance:  # triangular: v_max is never reached
        ta = math.sqrt(distance / a_max)
        return ta, 0.0, 2.0 * ta
    tc = (distance - a_max * ta * ta) / v_max
    return ta, tc, 2.0 * ta + tc


def travelled(t: np.ndarray, distance: float, v_max: float, a_max: float) -> np.ndarray:
    """Distance [m] covered by time t [s] along the time-optimal profile."""
    ta, tc, tf = straight_line_profile(distance, v_max, a_max)
    v = a_max * ta  # peak speed
    t = np.asarray(t, dtype=np.float64)
    s = np.where(t < ta, 0.5 * a_max * t * t, 0.5 * a_max * ta * ta + v * (t - ta))
    tb = np.clip(t - ta - tc, 0.0, ta)  # braking time elapsed
    s = np.where(t > ta + tc, 0.5 * a_max * ta * ta + v * tc + v * tb - 0.5 * a_max * tb * tb, s)
    return np.where(t >= tf, distance, s)


def speed_floor_J(distance: float, v_max: float, a_max: float, horizon: float, dt: float = 1e-3) -> float:
    """J [m s^2] of the ideal straight flight at the leader's limits (trapezoidal rule at ``dt``)."""
    if not (math.isfinite(v_max) and math.isfinite(a_max)):
        return 0.0
    t = np.arange(0.0, horizon + 0.5 * dt, dt)
    e = distance - travelled(t, distance, v_max, a_max)
    return float(np.trapezoid(t * e, t))
