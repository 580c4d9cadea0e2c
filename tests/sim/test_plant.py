"""Physics of the quadrotor + n-link cable plant (paper §II)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from pso_payload.sim.plant import (
    VehicleParams, derivative, fast_accelerations, hanging_state, simulate_open_loop, slices, state_size,
)
from pso_payload.sim.plant_massmatrix import energy, mass_matrix, point_positions, massmatrix_accelerations

E3 = np.array([0.0, 0.0, 1.0])


def random_state(params: VehicleParams, rng: np.random.Generator, rate: float = 2.0) -> np.ndarray:
    n = params.n
    s = hanging_state(params, rng.normal(size=3))
    sl = slices(n)
    q = rng.normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    w = rate * rng.normal(size=(n, 3))
    w -= np.sum(w * q, axis=1)[:, None] * q
    s[sl["v"]] = rng.normal(size=3)
    s[sl["q"]] = q.ravel()
    s[sl["w"]] = w.ravel()
    s[sl["R"]] = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix().ravel()
    s[sl["Omega"]] = rate * rng.normal(size=3)
    return s


def link_accelerations(params, state, a_quad, w_dot):
    """Accelerations of the link masses from the quadrotor and link angular accelerations."""
    n = params.n
    sl = slices(n)
    q = state[sl["q"]].reshape(n, 3)
    w = state[sl["w"]].reshape(n, 3)
    l = np.asarray(params.link_lengths)
    qdd = np.cross(w_dot, q) + np.cross(w, np.cross(w, q))
    return a_quad + np.cumsum(l[:, None] * qdd, axis=0)


VEHICLES = [
    VehicleParams(),  # paper, n = 3
    VehicleParams(link_masses=(0.3,), link_lengths=(1.0,)),
    VehicleParams(m_q=1.5, link_masses=(0.02, 0.03, 0.04, 0.05, 0.5), link_lengths=(0.1, 0.2, 0.3, 0.2, 0.1)),
]


@pytest.mark.parametrize("params", VEHICLES, ids=["paper", "n1", "n5"])
def test_fast_form_equals_lagrangian_mass_matrix_form(params):
    rng = np.random.default_rng(1)
    for _ in range(20):
        s = random_state(params, rng)
        f = rng.uniform(0, 20)
        tau = rng.normal(scale=0.05, size=3)
        Fd = rng.normal(size=3)
        a_ref, wd_ref, Od_ref = massmatrix_accelerations(params, s, f, tau, F_dis=Fd)
        a, wd, Od = fast_accelerations(params, s, f, tau, F_dis=Fd)
        np.testing.assert_allclose(a, a_ref, atol=1e-9 * (1 + np.abs(a_ref).max()))
        np.testing.assert_allclose(wd, wd_ref, atol=1e-9 * (1 + np.abs(wd_ref).max()))
        np.testing.assert_allclose(Od, Od_ref, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), f=st.floats(0, 40), vehicle=st.sampled_from(VEHICLES))
def test_centre_of_mass_accelerates_at_g_minus_thrust(seed, f, vehicle):
    """M_T a_cm = M_T g e3 - f R e3 + F_dis for any state: cable forces are internal."""
    rng = np.random.default_rng(seed)
    s = random_state(vehicle, rng)
    Fd = rng.normal(size=3)
    a_q, wd, _ = fast_accelerations(vehicle, s, f, (0, 0, 0), F_dis=Fd)
    a_links = link_accelerations(vehicle, s, a_q, wd)
    masses = np.array(vehicle.link_masses)
    a_cm = (vehicle.m_q * a_q + masses @ a_links) / vehicle.total_mass
    R = s[slices(vehicle.n)["R"]].reshape(3, 3)
    expected = vehicle.g * E3 - (f * R @ E3 - Fd) / vehicle.total_mass
    np.testing.assert_allclose(a_cm, expected, atol=1e-9)


@pytest.mark.parametrize("params", VEHICLES, ids=["paper", "n1", "n5"])
def test_mass_matrix_symmetric_positive_definite(params):
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.normal(size=(params.n, 3))
        q /= np.linalg.norm(q, axis=1)[:, None]
        M = mass_matrix(params, q)
        np.testing.assert_allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0


def test_link_constraints_are_kept_by_the_accelerations():
    """d^2/dt^2 |p_i - p_{i-1}|^2 = 0: q_i . q_i'' = -|q_i'|^2 and omega_i' is perpendicular to q_i."""
    params = VehicleParams()
    rng = np.random.default_rng(3)
    s = random_state(params, rng)
    _, wd, _ = fast_accelerations(params, s, 12.0, (0.01, 0.0, 0.0))
    q = s[slices(3)["q"]].reshape(3, 3)
    np.testing.assert_allclose(np.sum(wd * q, axis=1), 0.0, atol=1e-10)


def test_energy_conserved_in_free_fall():
    """f = 0, tau = 0, links spinning: T + V is constant up to RK4's O(dt^4) drift.

    Measured over 5 s: 4.5e-4 J at dt = 5 ms, 2.8e-5 J at 2.5 ms, against ~1350 J of potential
    energy turned into kinetic energy (relative 3e-7).
    """
    params = VehicleParams()
    s0 = random_state(params, np.random.default_rng(4), rate=3.0)
    drifts = []
    for dt in (0.005, 0.0025):
        traj = simulate_open_loop(params, s0, 0.0, (0, 0, 0), dt=dt, steps=int(round(5.0 / dt)))
        E = np.array([energy(params, s) for s in traj])
        drifts.append(np.max(np.abs(E - E[0])))
        exchanged = params.total_mass * params.g * (traj[-1, 2] - traj[0, 2])
    assert drifts[0] / exchanged < 1e-6, drifts
    assert 10 < drifts[0] / drifts[1] < 25, drifts  # fourth order: ratio ~16


def test_torque_free_body_conserves_inertial_angular_momentum():
    params = VehicleParams()
    s0 = random_state(params, np.random.default_rng(5), rate=4.0)
    traj = simulate_open_loop(params, s0, 9.0, (0, 0, 0), dt=0.005, steps=1000)
    sl = slices(params.n)
    J = np.asarray(params.inertia)
    H = np.array([s[sl["R"]].reshape(3, 3) @ (J * s[sl["Omega"]]) for s in traj])
    np.testing.assert_allclose(H, np.broadcast_to(H[0], H.shape), atol=1e-8 * np.linalg.norm(H[0]))


def test_single_link_swings_at_two_body_frequency():
    """Hover thrust, level attitude: small swing at sqrt(g / l * (m_q + m_1) / m_q)."""
    params = VehicleParams(link_masses=(0.25,), link_lengths=(0.75,))
    s0 = hanging_state(params, np.zeros(3))
    a0 = 0.02
    sl = slices(1)
    s0[sl["q"]] = [np.sin(a0), 0.0, np.cos(a0)]
    dt, steps = 0.002, 10000
    traj = simulate_open_loop(params, s0, params.total_mass * params.g, (0, 0, 0), dt=dt, steps=steps)
    qx = traj[:, sl["q"]][:, 0]
    t = np.arange(steps + 1) * dt
    up = np.where((qx[:-1] < 0) & (qx[1:] >= 0))[0]
    tc = t[up] - qx[up] * dt / (qx[up + 1] - qx[up])  # interpolated upward zero crossings
    omega = 2 * np.pi / np.mean(np.diff(tc))
    expected = np.sqrt(params.g / 0.75 * (params.m_q + 0.25) / params.m_q)
    assert abs(omega - expected) / expected < 1e-4, (omega, expected)


def test_rk4_agrees_with_dop853():
    """Fixed-step RK4 vs solve_ivp(DOP853, rtol = atol = 1e-12) over 0.5 s from a tumbling state.

    Measured max point-position error: 4e-4 m at dt = 10 ms, 2.0e-5 m at 5 ms, 1.2e-6 m at 2.5 ms
    (fourth order). Over longer spans the free triple pendulum is chaotic and errors grow.
    """
    params = VehicleParams()
    s0 = random_state(params, np.random.default_rng(6), rate=2.0)
    f, tau = 10.0, (0.002, -0.001, 0.0005)
    n = params.n
    p = params.record()

    def rhs(_t, y):
        ds = np.zeros_like(y)
        derivative(y, f, *tau, 0.0, 0.0, 0.0, p, ds, np.zeros(3 * n), np.zeros(3 * n))
        return ds

    ref = solve_ivp(rhs, (0, 0.5), s0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    errs = []
    for dt in (0.005, 0.0025):
        ours = simulate_open_loop(params, s0, f, tau, dt=dt, steps=int(round(0.5 / dt)))[-1]
        errs.append(np.max(np.linalg.norm(point_positions(params, ours) - point_positions(params, ref), axis=1)))
    assert errs[0] < 5e-5, errs  # metres
    assert errs[0] / errs[1] > 10, errs  # fourth order


def test_integrator_stays_on_the_manifold():
    params = VehicleParams()
    s0 = random_state(params, np.random.default_rng(7), rate=5.0)
    traj = simulate_open_loop(params, s0, 8.0, (0.01, 0.02, -0.01), dt=0.01, steps=500)
    sl = slices(params.n)
    for s in traj[::50]:
        q = s[sl["q"]].reshape(-1, 3)
        w = s[sl["w"]].reshape(-1, 3)
        R = s[sl["R"]].reshape(3, 3)
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-13)
        np.testing.assert_allclose(np.sum(q * w, axis=1), 0.0, atol=1e-12)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-13)
        assert np.linalg.det(R) > 0


def test_state_size_and_hanging_state():
    params = VehicleParams()
    s = hanging_state(params, [1.0, 2.0, -3.0])
    assert s.size == state_size(3) == 36
    np.testing.assert_allclose(point_positions(params, s)[-1], [1.0, 2.0, -2.25])


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"m_q": -1.0}, "vehicle.m_q"),
        ({"m_q": float("nan")}, "vehicle.m_q"),
        ({"inertia": (0.01, 0.0, 0.01)}, "vehicle.inertia"),
        ({"inertia": (0.01, 0.01)}, "vehicle.inertia"),
        ({"link_masses": (0.05, -0.05, 0.25)}, "vehicle.link_masses"),
        ({"link_lengths": (0.25, 0.25)}, "vehicle.link_lengths"),
        ({"link_lengths": (0.25, 0.0, 0.25)}, "vehicle.link_lengths"),
        ({"link_masses": (), "link_lengths": ()}, "vehicle.link_masses"),
        ({"max_thrust_to_weight": 0.9}, "vehicle.max_thrust_to_weight"),
        ({"body_radius": -0.1}, "vehicle.body_radius"),
    ],
)
def test_bad_vehicle_parameters_fail_with_the_key(kwargs, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        VehicleParams(**kwargs)
