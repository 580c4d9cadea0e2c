"""Quadrotor with an n-link cable payload (paper §II, eqs 1-12, corrected).

Frame: inertial {e1, e2, e3} with e3 = [0, 0, 1] pointing *down* (gravity); thrust is
``-f R e3``. The cable is n rigid massless links of length l_i with a point mass m_i at the
lower end of link i (the last one is the payload). Link directions q_i in S^2 point from the
upper to the lower end; omega_i is the link angular velocity, q_i . omega_i = 0 and
dq_i/dt = omega_i x q_i.

Two implementations of the same Euler-Lagrange dynamics exist:

* ``plant_massmatrix.mass_matrix`` / ``massmatrix_accelerations``: the paper's form M dX/dt = T - C
  (eqs 4-12) with the corrected signs (see docs/model.md), in plain numpy. Used by tests.
* :func:`derivative` (numba, here): an O(n) form that solves the link tensions of the same
  constrained system with a tridiagonal (Thomas) solve. It is what the simulator runs; the tests
  show that both give the same accelerations for random states. Kernels read the vehicle from a
  named record (``VehicleParams.record()``, records.py).

The plant's kernels compile with numba's ``error_model="numpy"``: a float division by zero gives
inf / nan (a diverged flight) instead of raising ZeroDivisionError, so no zero test guards each
division; for every nonzero divisor the arithmetic, hence every result, is bitwise the same
(docs/model.md §15).

State vector layout (float64, size 18 + 6n), see :func:`state_size`::

    [x (3), v (3), q_1..q_n (3n), omega_1..omega_n (3n), R row-major (9), Omega (3)]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from .records import F8, I8, PER_LINK, KernelRecord, kernel_field


G = 9.81  # m/s^2


@dataclass(frozen=True)
class VehicleParams(KernelRecord):
    """Quadrotor and cable parameters (paper §IV defaults), SI units."""

    KERNEL_DERIVED = (("n", I8), ("total_mass", F8), ("cable_length", F8), ("f_max", F8), ("swing_omega", F8))

    m_q: float = kernel_field(0.775)  # quadrotor mass [kg]
    inertia: tuple[float, float, float] = kernel_field((0.577e-2, 0.577e-2, 1.05e-2), shape=(3,))  # diag J [kg m^2]
    link_masses: tuple[float, ...] = kernel_field((0.05, 0.05, 0.25), shape=PER_LINK)  # m_1..m_n [kg], last = payload
    link_lengths: tuple[float, ...] = kernel_field((0.25, 0.25, 0.25), shape=PER_LINK)  # l_1..l_n [m]
    g: float = kernel_field(G)  # gravity [m/s^2]
    body_radius: float = kernel_field(0.25)  # quadrotor collision sphere [m]
    payload_radius: float = kernel_field(0.05)  # payload collision sphere [m]
    max_thrust_to_weight: float = 2.5  # f_max = ratio * M_T * g

    def __post_init__(self) -> None:
        object.__setattr__(self, "inertia", tuple(float(v) for v in self.inertia))
        object.__setattr__(self, "link_masses", tuple(float(v) for v in self.link_masses))
        object.__setattr__(self, "link_lengths", tuple(float(v) for v in self.link_lengths))
        _positive("vehicle.m_q", self.m_q)
        _positive("vehicle.g", self.g)
        _positive("vehicle.max_thrust_to_weight", self.max_thrust_to_weight)
        if self.max_thrust_to_weight <= 1.0:
            raise ValueError(f"vehicle.max_thrust_to_weight must be > 1 (it cannot hover), got {self.max_thrust_to_weight}")
        if len(self.inertia) != 3:
            raise ValueError(f"vehicle.inertia must have 3 diagonal entries [kg m^2], got {len(self.inertia)}")
        for v in self.inertia:
            _positive("vehicle.inertia", v)
        if len(self.link_masses) == 0:
            raise ValueError("vehicle.link_masses must list at least one link mass (n >= 1)")
        if len(self.link_masses) != len(self.link_lengths):
            raise ValueError(
                f"vehicle.link_masses ({len(self.link_masses)}) and vehicle.link_lengths "
                f"({len(self.link_lengths)}) must have the same length n"
            )
        for v in self.link_masses:
            _positive("vehicle.link_masses", v)
        for v in self.link_lengths:
            _positive("vehicle.link_lengths", v)
        for name in ("body_radius", "payload_radius"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) < 0:
                raise ValueError(f"vehicle.{name} must be >= 0 [m], got {getattr(self, name)}")

    @property
    def n(self) -> int:
        return len(self.link_masses)

    @property
    def total_mass(self) -> float:
        """M_T = m_q + sum m_i [kg], summed left to right (as the kernel's record holds it)."""
        total = self.m_q
        for m in self.link_masses:
            total += m
        return total

    @property
    def cable_length(self) -> float:
        """L = sum l_i [m], summed left to right."""
        length = 0.0
        for li in self.link_lengths:
            length += li
        return length

    @property
    def swing_omega(self) -> float:
        """The cable's first pendulum mode [rad/s], quadrotor free horizontally (shaper.pendulum_mode)."""
        from .shaper import pendulum_mode

        return pendulum_mode(self)

    @property
    def f_max(self) -> float:
        """Thrust limit max_thrust_to_weight x M_T x g [N]."""
        return self.max_thrust_to_weight * self.total_mass * self.g


def _positive(name: str, value: float) -> None:
    if not isinstance(value, (int, float, np.floating, np.integer)) or not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0 (SI units), got {value!r}")


def state_size(n: int) -> int:
    return 18 + 6 * n


def slices(n: int) -> dict[str, slice]:
    """Named slices into the state vector."""
    return {
        "x": slice(0, 3),
        "v": slice(3, 6),
        "q": slice(6, 6 + 3 * n),
        "w": slice(6 + 3 * n, 6 + 6 * n),
        "R": slice(6 + 6 * n, 15 + 6 * n),
        "Omega": slice(15 + 6 * n, 18 + 6 * n),
    }


def hanging_state(params: VehicleParams, quad_position) -> np.ndarray:
    """Rest state: cable straight down (q_i = e3), level attitude, zero velocities."""
    n = params.n
    s = np.zeros(state_size(n))
    sl = slices(n)
    s[sl["x"]] = quad_position
    s[sl["q"]] = np.tile([0.0, 0.0, 1.0], n)
    s[sl["R"]] = np.eye(3).ravel()
    return s


# --------------------------------------------------------------------------- numba kernels


class PlantWork(NamedTuple):
    """Scratch arrays of one RK4 step: stages k1..k4 and tmp (state size), tensions and solver work (3n)."""

    k1: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    tmp: np.ndarray
    tens: np.ndarray
    work: np.ndarray


@njit(cache=True, error_model="numpy")
def plant_work(n):
    """A PlantWork for n links (also callable from other kernels)."""
    m = 18 + 6 * n
    return PlantWork(np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(3 * n),
                     np.zeros(3 * n))


@njit(cache=True, error_model="numpy", _nrt=False)
def derivative(s, f, tx, ty, tz, fdx, fdy, fdz, veh, ds, tens, work):
    """ds/dt of the state for thrust f [N], body torque (tx,ty,tz) [N m] incl. tau_dis and
    quadrotor force disturbance F_dis [N]; ``veh`` a VehicleParams record. ``tens`` and ``work`` are scratch arrays of size >= 3n.

    Link tensions T_i solve the tridiagonal system from the rigid-link constraints
    q_i . (a_i - a_{i-1}) = -l_i |omega_i|^2; see docs/model.md.
    """
    mq = veh.m_q
    inertia = veh.inertia
    Jx = inertia[0]
    Jy = inertia[1]
    Jz = inertia[2]
    g = veh.g
    n = veh.n
    masses = veh.link_masses
    lengths = veh.link_lengths
    iq = 6
    iw = 6 + 3 * n
    iR = 6 + 6 * n
    iO = 15 + 6 * n
    # thrust direction R e3 = third column of R
    b3x = s[iR + 2]
    b3y = s[iR + 5]
    b3z = s[iR + 8]
    # force on the quadrotor except cable: m_q g e3 - f R e3 + F_dis
    F0x = -f * b3x + fdx
    F0y = -f * b3y + fdy
    F0z = mq * g - f * b3z + fdz
    # tridiagonal system: sub/super c[i] couples T_i and T_{i+1}; diag d[i]; rhs r[i]
    # work[0:n] = diag, work[n:2n] = off-diagonal (i, i+1), work[2n:3n] = rhs
    for i in range(n):
        mi = masses[i]
        mprev = mq if i == 0 else masses[i - 1]
        li = lengths[i]
        wx = s[iw + 3 * i]
        wy = s[iw + 3 * i + 1]
        wz = s[iw + 3 * i + 2]
        work[i] = -(1.0 / mi + 1.0 / mprev)
        r = -li * (wx * wx + wy * wy + wz * wz)
        if i == 0:
            # q_1 . (g e3 - F0/m_q) = q_1 . (f R e3 - F_dis)/m_q
            r -= (s[iq] * (f * b3x - fdx) + s[iq + 1] * (f * b3y - fdy) + s[iq + 2] * (f * b3z - fdz)) / mq
        work[2 * n + i] = r
        if i < n - 1:
            cdot = s[iq + 3 * i] * s[iq + 3 * i + 3] + s[iq + 3 * i + 1] * s[iq + 3 * i + 4] + s[iq + 3 * i + 2] * s[iq + 3 * i + 5]
            work[n + i] = cdot / mi
    # Thomas algorithm (symmetric tridiagonal, diagonally dominant)
    for i in range(1, n):
        m_ = work[n + i - 1] / work[i - 1]
        work[i] -= m_ * work[n + i - 1]
        work[2 * n + i] -= m_ * work[2 * n + i - 1]
    tens[n - 1] = work[3 * n - 1] / work[n - 1]
    for i in range(n - 2, -1, -1):
        tens[i] = (work[2 * n + i] - work[n + i] * tens[i + 1]) / work[i]
    # quadrotor acceleration (the first link pulls it along q_1 with T_1)
    T1 = tens[0]
    ax_prev = (F0x + T1 * s[iq]) / mq
    ay_prev = (F0y + T1 * s[iq + 1]) / mq
    az_prev = (F0z + T1 * s[iq + 2]) / mq
    ds[0] = s[3]
    ds[1] = s[4]
    ds[2] = s[5]
    ds[3] = ax_prev
    ds[4] = ay_prev
    ds[5] = az_prev
    for i in range(n):
        mi = masses[i]
        li = lengths[i]
        qx = s[iq + 3 * i]
        qy = s[iq + 3 * i + 1]
        qz = s[iq + 3 * i + 2]
        wx = s[iw + 3 * i]
        wy = s[iw + 3 * i + 1]
        wz = s[iw + 3 * i + 2]
        Ti = tens[i]
        Tn = tens[i + 1] if i < n - 1 else 0.0
        if i < n - 1:
            nx = s[iq + 3 * i + 3]
            ny = s[iq + 3 * i + 4]
            nz = s[iq + 3 * i + 5]
        else:
            nx = 0.0
            ny = 0.0
            nz = 0.0
        ax = (-Ti * qx + Tn * nx) / mi
        ay = (-Ti * qy + Tn * ny) / mi
        az = g + (-Ti * qz + Tn * nz) / mi
        # q_i'' = (a_i - a_{i-1}) / l_i ; omega_i' = q_i x q_i''
        ddx = (ax - ax_prev) / li
        ddy = (ay - ay_prev) / li
        ddz = (az - az_prev) / li
        ds[iw + 3 * i] = qy * ddz - qz * ddy
        ds[iw + 3 * i + 1] = qz * ddx - qx * ddz
        ds[iw + 3 * i + 2] = qx * ddy - qy * ddx
        # q_i' = omega_i x q_i
        ds[iq + 3 * i] = wy * qz - wz * qy
        ds[iq + 3 * i + 1] = wz * qx - wx * qz
        ds[iq + 3 * i + 2] = wx * qy - wy * qx
        ax_prev = ax
        ay_prev = ay
        az_prev = az
    # attitude: R' = R hat(Omega); J Omega' = tau - Omega x J Omega  (eq 3, corrected sign)
    Ox = s[iO]
    Oy = s[iO + 1]
    Oz = s[iO + 2]
    for r in range(3):
        a = s[iR + 3 * r]
        b = s[iR + 3 * r + 1]
        c = s[iR + 3 * r + 2]
        ds[iR + 3 * r] = b * Oz - c * Oy
        ds[iR + 3 * r + 1] = c * Ox - a * Oz
        ds[iR + 3 * r + 2] = a * Oy - b * Ox
    ds[iO] = (tx - (Oy * Jz * Oz - Oz * Jy * Oy)) / Jx
    ds[iO + 1] = (ty - (Oz * Jx * Ox - Ox * Jz * Oz)) / Jy
    ds[iO + 2] = (tz - (Ox * Jy * Oy - Oy * Jx * Ox)) / Jz


@njit(cache=True, error_model="numpy")
def project(s, n):
    """Project onto the manifold: |q_i| = 1, omega_i . q_i = 0, R in SO(3) (Gram-Schmidt)."""
    iq = 6
    iw = 6 + 3 * n
    iR = 6 + 6 * n
    for i in range(n):
        qx = s[iq + 3 * i]
        qy = s[iq + 3 * i + 1]
        qz = s[iq + 3 * i + 2]
        inv = 1.0 / np.sqrt(qx * qx + qy * qy + qz * qz)
        qx *= inv
        qy *= inv
        qz *= inv
        s[iq + 3 * i] = qx
        s[iq + 3 * i + 1] = qy
        s[iq + 3 * i + 2] = qz
        d = s[iw + 3 * i] * qx + s[iw + 3 * i + 1] * qy + s[iw + 3 * i + 2] * qz
        s[iw + 3 * i] -= d * qx
        s[iw + 3 * i + 1] -= d * qy
        s[iw + 3 * i + 2] -= d * qz
    # Gram-Schmidt on the columns of R (row-major storage)
    c0x = s[iR]
    c0y = s[iR + 3]
    c0z = s[iR + 6]
    inv = 1.0 / np.sqrt(c0x * c0x + c0y * c0y + c0z * c0z)
    c0x *= inv
    c0y *= inv
    c0z *= inv
    c1x = s[iR + 1]
    c1y = s[iR + 4]
    c1z = s[iR + 7]
    d = c0x * c1x + c0y * c1y + c0z * c1z
    c1x -= d * c0x
    c1y -= d * c0y
    c1z -= d * c0z
    inv = 1.0 / np.sqrt(c1x * c1x + c1y * c1y + c1z * c1z)
    c1x *= inv
    c1y *= inv
    c1z *= inv
    s[iR] = c0x
    s[iR + 3] = c0y
    s[iR + 6] = c0z
    s[iR + 1] = c1x
    s[iR + 4] = c1y
    s[iR + 7] = c1z
    s[iR + 2] = c0y * c1z - c0z * c1y
    s[iR + 5] = c0z * c1x - c0x * c1z
    s[iR + 8] = c0x * c1y - c0y * c1x


@njit(cache=True, error_model="numpy", _nrt=False)
def rk4_step(s, f, tx, ty, tz, fdx, fdy, fdz, veh, dt, ws):
    """One classical RK4 step of length dt [s] with inputs held (zero-order hold), then project.

    ``ws``: a :class:`PlantWork` of scratch arrays. Updates s in place.
    """
    m = s.shape[0]
    k1, k2, k3, k4, tmp, tens, work = ws
    derivative(s, f, tx, ty, tz, fdx, fdy, fdz, veh, k1, tens, work)
    for j in range(m):
        tmp[j] = s[j] + 0.5 * dt * k1[j]
    derivative(tmp, f, tx, ty, tz, fdx, fdy, fdz, veh, k2, tens, work)
    for j in range(m):
        tmp[j] = s[j] + 0.5 * dt * k2[j]
    derivative(tmp, f, tx, ty, tz, fdx, fdy, fdz, veh, k3, tens, work)
    for j in range(m):
        tmp[j] = s[j] + dt * k3[j]
    derivative(tmp, f, tx, ty, tz, fdx, fdy, fdz, veh, k4, tens, work)
    for j in range(m):
        s[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    project(s, veh.n)


def fast_accelerations(params: VehicleParams, state: np.ndarray, f: float, tau, F_dis=(0, 0, 0)):
    """Python wrapper of :func:`derivative` returning (a_quad, omega_dot (n,3), Omega_dot)."""
    n = params.n
    ds = np.zeros_like(state)
    derivative(
        np.ascontiguousarray(state, dtype=np.float64), float(f), float(tau[0]), float(tau[1]), float(tau[2]),
        float(F_dis[0]), float(F_dis[1]), float(F_dis[2]), params.record(), ds, np.zeros(3 * n), np.zeros(3 * n),
    )
    sl = slices(n)
    return ds[3:6], ds[sl["w"]].reshape(n, 3), ds[sl["Omega"]]


def simulate_open_loop(params: VehicleParams, state: np.ndarray, f: float, tau, dt: float, steps: int, F_dis=(0, 0, 0)):
    """Integrate with constant inputs; returns states (steps+1, size). For tests and docs."""
    n = params.n
    s = np.array(state, dtype=np.float64)
    m = s.size
    out = np.empty((steps + 1, m))
    out[0] = s
    veh = params.record()
    ws = plant_work(n)
    for k in range(steps):
        rk4_step(s, float(f), float(tau[0]), float(tau[1]), float(tau[2]), float(F_dis[0]), float(F_dis[1]),
                 float(F_dis[2]), veh, float(dt), ws)
        out[k + 1] = s
    return out
