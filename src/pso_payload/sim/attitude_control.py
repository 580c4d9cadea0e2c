"""PID attitude control (paper §III.C, eqs 44-46) with torque output.

U_a = k_p (eta_d - eta) - k_d eta' + k_i int(eta_d - eta) per Euler angle eta = (phi, theta, psi)
(ZYX), with eta' the true Euler-angle rates from the body rates. ``scaling="inertia"`` returns
tau = J U (gains in 1/s^2, 1/s, 1/s^3: the loop has the same poles on every axis whatever the
inertia); ``scaling="torque"`` returns tau = U (gains in N m per rad: the reading of the paper's
printed gains). Desired angle rates are zero (paper). See docs/model.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from .position_control import vec3
from .records import B1, KernelRecord, kernel_field

SCALINGS = ("inertia", "torque")


@dataclass(frozen=True)
class AttitudeControlParams(KernelRecord):
    kp: tuple[float, float, float] = kernel_field((1600.0, 1600.0, 400.0), shape=(3,))
    kd: tuple[float, float, float] = kernel_field((64.0, 64.0, 32.0), shape=(3,))
    ki: tuple[float, float, float] = kernel_field((800.0, 800.0, 100.0), shape=(3,))
    # tau = J U (the record's inertia_scaling True) or tau = U
    scaling: str = kernel_field("inertia", B1, name="inertia_scaling", convert=lambda s: s == "inertia")
    integral_limit: float = kernel_field(0.5)  # |int(eta_d - eta)| <= limit [rad s] (anti-windup)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", vec3("control.attitude.kp", self.kp))
        object.__setattr__(self, "kd", vec3("control.attitude.kd", self.kd, allow_zero=True))
        object.__setattr__(self, "ki", vec3("control.attitude.ki", self.ki, allow_zero=True))
        if self.scaling not in SCALINGS:
            raise ValueError(f"control.attitude.scaling must be one of {SCALINGS}, got {self.scaling!r}")
        if not (self.integral_limit > 0):
            raise ValueError(f"control.attitude.integral_limit must be > 0 [rad s], got {self.integral_limit}")


@njit(cache=True, error_model="numpy", _nrt=False)
def euler_zyx(R, iR):
    """(phi, theta, psi) of R = Rz(psi) Ry(theta) Rx(phi), R row-major at R[iR:iR+9]."""
    r20 = R[iR + 6]
    r20 = -1.0 if r20 < -1.0 else (1.0 if r20 > 1.0 else r20)
    theta = -math.asin(r20)
    phi = math.atan2(R[iR + 7], R[iR + 8])
    psi = math.atan2(R[iR + 3], R[iR])
    return phi, theta, psi


@njit(cache=True, error_model="numpy")
def euler_rates(phi, theta, p, q, r):
    """eta' = W(eta) Omega for ZYX angles [rad/s]."""
    ct = math.cos(theta)
    ct = ct if abs(ct) > 1e-6 else 1e-6
    tt = math.sin(theta) / ct
    sp = math.sin(phi)
    cp = math.cos(phi)
    return p + sp * tt * q + cp * tt * r, cp * q - sp * r, (sp * q + cp * r) / ct


@njit(cache=True, error_model="numpy", _nrt=False)
def _pid_axis(err, rate, integ, a, ap, Ja, dt):
    lim = ap.integral_limit
    i = integ[a] + err * dt
    i = -lim if i < -lim else (lim if i > lim else i)
    integ[a] = i
    kp, kd, ki = ap.kp, ap.kd, ap.ki
    u = kp[a] * err - kd[a] * rate + ki[a] * i
    return u * Ja if ap.inertia_scaling else u


@njit(cache=True, error_model="numpy", _nrt=False)
def pid_torque(phi, theta, psi, phi_d, theta_d, psi_d, dphi, dtheta, dpsi, integ, ap, J, dt):
    """Eqs (44)-(46); updates the integrator ``integ`` (3,) in place; returns (tx, ty, tz) [N m].

    ap = an AttitudeControlParams record; J = the diagonal inertia (3,) [kg m^2].
    """
    epsi = psi_d - psi
    epsi = math.atan2(math.sin(epsi), math.cos(epsi))  # wrap the yaw error
    tx = _pid_axis(phi_d - phi, dphi, integ, 0, ap, J[0], dt)
    ty = _pid_axis(theta_d - theta, dtheta, integ, 1, ap, J[1], dt)
    tz = _pid_axis(epsi, dpsi, integ, 2, ap, J[2], dt)
    return tx, ty, tz
