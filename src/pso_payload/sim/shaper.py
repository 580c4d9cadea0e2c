"""Swing-aware reference: the cable's first pendulum mode and a zero-vibration (ZV) input shaper
(issue 20, ``planner.shaper``; docs/model.md §16).

**Mode.** Linearised about hover with small link angles theta_j and no horizontal force on the
quadrotor (it is free to move horizontally at x_0), the chain's horizontal coordinates
x_j = x_0 + sum_{i<=j} l_i theta_i give the generalised eigenproblem K u = omega^2 M u in (x_0, theta):
M_00 = M_T, M_0j = M_j l_j, M_ij = M_max(i,j) l_i l_j, K = diag(0, g M_j l_j), with M_j = sum_{i>=j} m_i the
mass below link j. ``pendulum_mode`` is the smallest non-zero omega (4.435 rad/s on the paper's vehicle).

**ZV shaper** (Singer & Seering), undamped mode: the reference is the sum of two copies of itself,
A_1 = 1 / (1 + K_z) at 0 and A_2 = K_z / (1 + K_z) delayed by tau = pi / omega_d, K_z = exp(-zeta pi /
sqrt(1 - zeta^2)), omega_d = omega sqrt(1 - zeta^2); zeta = 0: 1/2 and 1/2 at half a period (0.708 s).
A linear pendulum at omega driven by the shaped reference ends a move without residual swing. The
shaped reference lags the leader by tau / 2 on average (the planner's reaction to obstacles too).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

SHAPERS = ("none", "zv")


def pendulum_mode(vehicle) -> float:
    """The first non-zero pendulum frequency omega [rad/s] of the vehicle (module docstring)."""
    m = np.asarray(vehicle.link_masses, dtype=np.float64)
    l = np.asarray(vehicle.link_lengths, dtype=np.float64)
    n = m.size
    below = np.cumsum(m[::-1])[::-1]  # M_j
    M = np.zeros((n + 1, n + 1))
    M[0, 0] = vehicle.m_q + m.sum()
    for j in range(n):
        M[0, j + 1] = M[j + 1, 0] = below[j] * l[j]
        for i in range(n):
            M[i + 1, j + 1] = below[max(i, j)] * l[i] * l[j]
    K = np.zeros_like(M)
    K[1:, 1:] = np.diag(vehicle.g * below * l)
    w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
    return float(np.sqrt(np.min(w2[w2 > 1e-9 * w2.max()])))


def zv_impulses(omega: float, zeta: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(times [s], amplitudes) of the ZV shaper of a mode at omega [rad/s] with damping ratio zeta."""
    kz = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))
    tau = math.pi / (omega * math.sqrt(1.0 - zeta * zeta))
    return np.array([0.0, tau]), np.array([1.0 / (1.0 + kz), kz / (1.0 + kz)])


def history_rows(delay: float, dt: float) -> int:
    """Rows of the reference history a delay of ``delay`` seconds at step dt needs (ring buffer)."""
    return int(math.floor(delay / dt)) + 2


@njit(cache=True, error_model="numpy", _nrt=False)
def shape(hist, k, ref, init, delay_steps):
    """ZV-shaped reference at step k: 1/2 ref(t_k) + 1/2 ref(t_k - tau), ref(t - tau) interpolated
    linearly between the stored steps (tau = delay_steps x dt, fractional); before t = tau the
    initial reference ``init``. ``hist`` (R, 9) is a ring buffer of (position, velocity, acceleration);
    ``ref`` (9,) the unshaped reference now; returns the shaped one (written into ``ref``)."""
    rows = hist.shape[0]
    slot = k % rows
    for j in range(9):
        hist[slot, j] = ref[j]
    m = int(math.floor(delay_steps))
    f = delay_steps - m
    for j in range(9):
        a = hist[(k - m) % rows, j] if k - m >= 0 else init[j]
        b = hist[(k - m - 1) % rows, j] if k - m - 1 >= 0 else init[j]
        ref[j] = 0.5 * ref[j] + 0.5 * ((1.0 - f) * a + f * b)
    return ref
