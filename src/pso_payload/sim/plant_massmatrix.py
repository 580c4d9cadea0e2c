"""The paper's mass-matrix form of the plant (§II, eqs 4-12, corrected) in plain numpy, plus energy.

A second implementation, for tests and docs: ``plant.derivative`` (the O(n) tension form the
simulator runs) must give the same accelerations. State layout: ``plant.slices``.
"""

from __future__ import annotations

import numpy as np

from .plant import VehicleParams, slices


def hat(v: np.ndarray) -> np.ndarray:
    """Skew matrix: hat(a) @ b = a x b."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _mass_sums(masses: np.ndarray) -> np.ndarray:
    """M_0i = sum_{a >= i} m_a (mass carried by link i) [kg]."""
    return np.cumsum(masses[::-1])[::-1]


def mass_matrix(params: VehicleParams, q: np.ndarray) -> np.ndarray:
    """Eq (5)-(8): M for X = [v, omega_1..omega_n], shape (3+3n, 3+3n).

    M_qi = M_0i = sum_{a>=i} m_a and M_cij = sum_{a>=max(i,j)} m_a.
    """
    n = params.n
    m = np.asarray(params.link_masses)
    l = np.asarray(params.link_lengths)
    m0 = _mass_sums(m)
    q = np.asarray(q).reshape(n, 3)
    M = np.zeros((3 + 3 * n, 3 + 3 * n))
    M[:3, :3] = params.total_mass * np.eye(3)
    for i in range(n):
        blk = -m0[i] * l[i] * hat(q[i])  # eq (6)
        M[:3, 3 + 3 * i : 6 + 3 * i] = blk
        M[3 + 3 * i : 6 + 3 * i, :3] = -blk  # eq (7)
        for j in range(n):
            mij = m0[max(i, j)]
            if i == j:
                M[3 + 3 * i : 6 + 3 * i, 3 + 3 * j : 6 + 3 * j] = mij * l[i] ** 2 * np.eye(3)
            else:
                M[3 + 3 * i : 6 + 3 * i, 3 + 3 * j : 6 + 3 * j] = -mij * l[i] * l[j] * hat(q[i]) @ hat(q[j])
    return M


def massmatrix_accelerations(params: VehicleParams, state: np.ndarray, f: float, tau, F_dis=(0, 0, 0), tau_dis=(0, 0, 0)):
    """Solve M dX/dt = T - C (eqs 4, 9-12, corrected) and eq (3) with the right gyroscopic sign.

    Returns (a_quad (3,), omega_dot (n,3), Omega_dot (3,)).
    """
    n = params.n
    sl = slices(n)
    q = state[sl["q"]].reshape(n, 3)
    w = state[sl["w"]].reshape(n, 3)
    R = state[sl["R"]].reshape(3, 3)
    Om = state[sl["Omega"]]
    m = np.asarray(params.link_masses)
    l = np.asarray(params.link_lengths)
    m0 = _mass_sums(m)
    e3 = np.array([0.0, 0.0, 1.0])
    g = params.g
    rhs = np.zeros(3 + 3 * n)
    # T - C for the translational row, eqs (10), (11): C_r = -sum M_0i l_i |w_i|^2 q_i - M_T g e3
    rhs[:3] = -f * R @ e3 + np.asarray(F_dis, float) + params.total_mass * g * e3
    for i in range(n):
        rhs[:3] += m0[i] * l[i] * (w[i] @ w[i]) * q[i]
    # link rows, eq (12) corrected: C_wi = -sum_{j!=i} M_cij l_i l_j |w_j|^2 hat(q_i) q_j - M_0i g l_i hat(q_i) e3
    for i in range(n):
        c = -m0[i] * g * l[i] * hat(q[i]) @ e3
        for j in range(n):
            if j != i:
                c -= m0[max(i, j)] * l[i] * l[j] * (w[j] @ w[j]) * hat(q[i]) @ q[j]
        rhs[3 + 3 * i : 6 + 3 * i] = -c
    X = np.linalg.solve(mass_matrix(params, q), rhs)
    J = np.asarray(params.inertia)
    Om_dot = (np.asarray(tau, float) + np.asarray(tau_dis, float) - np.cross(Om, J * Om)) / J
    return X[:3], X[3:].reshape(n, 3), Om_dot


def point_positions(params: VehicleParams, state: np.ndarray) -> np.ndarray:
    """Positions of the quadrotor and the n link masses, shape (n+1, 3) [m]."""
    n = params.n
    sl = slices(n)
    q = state[sl["q"]].reshape(n, 3)
    l = np.asarray(params.link_lengths)
    return np.vstack([state[sl["x"]], state[sl["x"]] + np.cumsum(l[:, None] * q, axis=0)])


def point_velocities(params: VehicleParams, state: np.ndarray) -> np.ndarray:
    n = params.n
    sl = slices(n)
    q = state[sl["q"]].reshape(n, 3)
    w = state[sl["w"]].reshape(n, 3)
    l = np.asarray(params.link_lengths)
    qd = np.cross(w, q)
    return np.vstack([state[sl["v"]], state[sl["v"]] + np.cumsum(l[:, None] * qd, axis=0)])


def energy(params: VehicleParams, state: np.ndarray) -> float:
    """Total mechanical energy T + V [J] (V = -sum m g e3 . p, e3 down)."""
    masses = np.array([params.m_q, *params.link_masses])
    p = point_positions(params, state)
    v = point_velocities(params, state)
    Om = state[slices(params.n)["Omega"]]
    kin = 0.5 * np.sum(masses * np.sum(v * v, axis=1)) + 0.5 * Om @ (np.asarray(params.inertia) * Om)
    return float(kin - params.g * np.sum(masses * p[:, 2]))


