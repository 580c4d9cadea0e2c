"""The vehicle's controllers together (§III.B-C): presets and one control sample.

Sliding-mode position control (position_control.py) turns the leader's state into a thrust
vector, thrust magnitude and desired roll/pitch; PID attitude control (attitude_control.py)
turns those into body torques. ``control_step`` is that chain for one sample; the closed-loop
kernel and the hover linearisation (stability.py) both call it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from numba import njit

from .attitude_control import AttitudeControlParams, euler_rates, euler_zyx, pid_torque
from .position_control import PositionControlParams, smc_force, thrust_and_attitude


@dataclass(frozen=True)
class ControlParams:
    """Position (§III.B) and attitude (§III.C) control presets."""

    position: PositionControlParams = field(default_factory=PositionControlParams)
    attitude: AttitudeControlParams = field(default_factory=AttitudeControlParams)


def paper_printed_control() -> ControlParams:
    """The gains printed in §IV, read as SI (k_p, k_d, k_i as torque gains; Lambda, M as SMC)."""
    return ControlParams(
        position=PositionControlParams(lam=(0.04, 0.04, 0.8), k_switch=(0.06, 0.06, 0.08), phi=(0.01, 0.01, 0.01)),
        attitude=AttitudeControlParams(kp=(0.05, 0.05, 0.08), kd=(0.6, 0.6, 0.8), ki=(0.15, 0.15, 0.1),
                                       scaling="torque"),
    )


@njit(cache=True, error_model="numpy", _nrt=False)
def control_step(s, lx, ly, lz, lvx, lvy, lvz, lax, lay, laz, pos, att, veh, integ, dt):
    """Sliding-mode position control (eqs 27-31) then PID attitude control (eqs 44-46), one sample.

    The quadrotor reference is the leader (a virtual payload point) raised by the cable length:
    r_p = r_leader - L e3. ``pos``, ``att``, ``veh``: position/attitude/vehicle records (records.py).
    Returns (f [N], tau_x, tau_y, tau_z [N m], phi_d, theta_d [rad]); updates the attitude
    integrators ``integ`` in place.
    """
    n = veh.n
    iR = 6 + 6 * n
    iO = 15 + 6 * n
    phi, theta, psi = euler_zyx(s, iR)
    ux, uy, uz = smc_force(lx - s[0], ly - s[1], lz - veh.cable_length - s[2], lvx - s[3], lvy - s[4], lvz - s[5],
                           lax, lay, laz, pos, veh.total_mass, veh.g)
    f, phi_d, theta_d = thrust_and_attitude(ux, uy, uz, psi, pos.tan_max_tilt, veh.f_max, s[iR + 2], s[iR + 5],
                                            s[iR + 8])
    dphi, dth, dpsi = euler_rates(phi, theta, s[iO], s[iO + 1], s[iO + 2])
    tx, ty, tz = pid_torque(phi, theta, psi, phi_d, theta_d, 0.0, dphi, dth, dpsi, integ, att, veh.inertia, dt)
    return f, tx, ty, tz, phi_d, theta_d
