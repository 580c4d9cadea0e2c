"""Sliding-mode position control (paper §III.B, eqs 26-31, corrected).

Errors (27)-(28): e = r_p - r_q, e_v = r_p' - r_q' (r_p: the quadrotor reference, the leader
point raised by the cable length). Sliding surface (29): S = Lambda e + e_v.
For the lumped translational model M_T r_q'' = U + M_T g e3 + Delta (cable swing is treated as
a bounded disturbance), the law

    U = M_T (r_p'' + Lambda e_v + K sat(S / phi) - g e3)                       (31, corrected)

gives S' = -K sat(S / phi) + Delta / M_T, i.e. the reaching law of Theorem 1 with a boundary
layer phi against chattering. U is the desired thrust vector -f R e3; it is turned into a thrust
magnitude and desired roll/pitch (yaw 0) by :func:`thrust_and_attitude`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from .records import F8, KernelRecord, kernel_field


def vec3(name: str, v, allow_zero: bool = False) -> tuple[float, float, float]:
    t = tuple(float(x) for x in v)
    if len(t) != 3:
        raise ValueError(f"{name} must have 3 entries (x, y, z), got {len(t)}")
    for x in t:
        if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
            raise ValueError(f"{name} entries must be finite and {'>= 0' if allow_zero else '> 0'}, got {t}")
    return t


@dataclass(frozen=True)
class PositionControlParams(KernelRecord):
    """Sliding-mode gains: Lambda [1/s], K [m/s^2], boundary layer phi [m/s], tilt limit [rad]."""

    KERNEL_DERIVED = (("tan_max_tilt", F8),)

    lam: tuple[float, float, float] = kernel_field((0.8, 0.8, 1.2), shape=(3,))  # Lambda [1/s]
    k_switch: tuple[float, float, float] = kernel_field((1.5, 1.5, 3.0), shape=(3,))  # K [m/s^2]
    phi: tuple[float, float, float] = kernel_field((1.0, 1.0, 1.0), shape=(3,))  # boundary layer [m/s]
    max_tilt: float = kernel_field(0.6)  # [rad]

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", vec3("control.position.lam", self.lam))
        object.__setattr__(self, "k_switch", vec3("control.position.k_switch", self.k_switch, allow_zero=True))
        object.__setattr__(self, "phi", vec3("control.position.phi", self.phi))
        if not (0 < self.max_tilt < math.pi / 2):
            raise ValueError(f"control.position.max_tilt must be in (0, pi/2) rad, got {self.max_tilt}")

    @property
    def tan_max_tilt(self) -> float:
        """tan(max_tilt) [-], once per flight instead of every control step (the same libm tan, the same bits)."""
        return math.tan(self.max_tilt)


@njit(cache=True, error_model="numpy")
def _sat(x):
    return -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)


@njit(cache=True, error_model="numpy")
def smc_force(ex, ey, ez, evx, evy, evz, apx, apy, apz, cp, MT, g):
    """Desired thrust vector U = -f R e3 [N] from eq (31, corrected); cp = a PositionControlParams record."""
    lam, K, phi = cp.lam, cp.k_switch, cp.phi
    sx = lam[0] * ex + evx
    sy = lam[1] * ey + evy
    sz = lam[2] * ez + evz
    ux = MT * (apx + lam[0] * evx + K[0] * _sat(sx / phi[0]))
    uy = MT * (apy + lam[1] * evy + K[1] * _sat(sy / phi[1]))
    uz = MT * (apz + lam[2] * evz + K[2] * _sat(sz / phi[2]) - g)
    return ux, uy, uz


@njit(cache=True, error_model="numpy")
def thrust_and_attitude(ux, uy, uz, psi, tan_max_tilt, f_max, b3x, b3y, b3z):
    """From U = -f R e3 to (f, phi_d, theta_d) with psi_d = 0 (ZYX Euler angles).

    The tilt of U is limited to max_tilt (given as ``tan_max_tilt``) keeping its vertical part; f = -U . (R e3),
    clipped to [0, f_max] (thrust along the body axis the vehicle actually has). With R = Rz Ry(theta) Rx(phi)
    the body axis R e3 = [cos(phi) sin(theta), -sin(phi), cos(phi) cos(theta)] for psi = 0.
    """
    up = -uz if -uz > 1e-9 else 1e-9  # upward component of U (e3 points down)
    h = math.sqrt(ux * ux + uy * uy)
    hmax = up * tan_max_tilt
    if h > hmax:
        ux *= hmax / h
        uy *= hmax / h
    # rotate into the yaw frame so that psi_d = 0 is followed from the current heading
    c = math.cos(psi)
    s = math.sin(psi)
    bx = c * ux + s * uy
    by = -s * ux + c * uy
    nrm = math.sqrt(bx * bx + by * by + up * up)
    # desired body axis b3_d = -U / |U|
    dx = -bx / nrm
    dy = -by / nrm
    dz = up / nrm
    phi_d = math.asin(-dy if -dy < 1.0 else 1.0)
    theta_d = math.atan2(dx, dz)
    f = -(ux * b3x + uy * b3y - up * b3z)
    f = 0.0 if f < 0.0 else (f_max if f > f_max else f)
    return f, phi_d, theta_d
