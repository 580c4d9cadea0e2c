"""Sliding-mode position control (§III.B) and PID attitude control (§III.C)."""


import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pso_payload.sim.attitude_control import AttitudeControlParams, euler_rates, euler_zyx
from pso_payload.sim.control import ControlParams, paper_printed_control
from pso_payload.sim.plant import VehicleParams
from pso_payload.sim.position_control import PositionControlParams, smc_force, thrust_and_attitude
from pso_payload.sim.sim_config import SimConfig
from pso_payload.sim.stability import linearise_hover

MT = VehicleParams().total_mass
G = 9.81
vec = st.lists(st.floats(-5, 5), min_size=3, max_size=3)


@settings(max_examples=100, deadline=None)
@given(e=vec, ev=vec, ap=vec)
def test_smc_gives_the_reaching_law_on_the_lumped_model(e, ev, ap):
    """M_T r_q'' = U + M_T g e3  =>  S' = Lambda e_v + r_p'' - r_q'' = -K sat(S / phi)."""
    p = PositionControlParams(lam=(0.8, 0.9, 1.2), k_switch=(1.5, 1.7, 3.0), phi=(1.0, 0.5, 2.0))
    cp = p.record()
    U = np.array(smc_force(*e, *ev, *ap, cp, MT, G))
    r_q_dd = (U + MT * G * np.array([0, 0, 1.0])) / MT
    S = np.array(p.lam) * e + ev
    S_dot = np.array(p.lam) * ev + ap - r_q_dd
    expected = -np.array(p.k_switch) * np.clip(S / np.array(p.phi), -1, 1)
    np.testing.assert_allclose(S_dot, expected, atol=1e-10)


def test_hover_thrust_and_level_attitude():
    f, phi, theta = thrust_and_attitude(0.0, 0.0, -MT * G, 0.0, math.tan(0.6), 50.0, 0.0, 0.0, 1.0)
    assert f == pytest.approx(MT * G) and phi == 0.0 and theta == 0.0


@settings(max_examples=100, deadline=None)
@given(ux=st.floats(-3, 3), uy=st.floats(-3, 3), uz=st.floats(-20, -5))
def test_desired_attitude_points_thrust_along_U(ux, uy, uz):
    f, phi, theta = thrust_and_attitude(ux, uy, uz, 0.0, math.tan(1.2), 1e3, 0.0, 0.0, 1.0)
    R = Rotation.from_euler("ZYX", [0.0, theta, phi]).as_matrix()
    U = np.array([ux, uy, uz])
    np.testing.assert_allclose(-R @ [0, 0, 1.0], U / np.linalg.norm(U), atol=1e-12)


def test_tilt_limit_keeps_the_vertical_component():
    f, phi, theta = thrust_and_attitude(100.0, 0.0, -MT * G, 0.0, math.tan(0.5), 1e3, 0.0, 0.0, 1.0)
    assert abs(theta) == pytest.approx(0.5)


@settings(max_examples=50, deadline=None)
@given(phi=st.floats(-1.2, 1.2), theta=st.floats(-1.2, 1.2), psi=st.floats(-3.1, 3.1))
def test_euler_zyx_inverts_the_rotation(phi, theta, psi):
    R = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
    np.testing.assert_allclose(euler_zyx(R.ravel(), 0), (phi, theta, psi), atol=1e-9)


def test_euler_rates_match_finite_differences():
    rng = np.random.default_rng(0)
    for _ in range(20):
        eta = rng.uniform(-0.8, 0.8, 3)
        Om = rng.normal(size=3)
        R = Rotation.from_euler("ZYX", eta[::-1]).as_matrix()
        h = 1e-6
        R2 = R @ Rotation.from_rotvec(Om * h).as_matrix()
        R1 = R @ Rotation.from_rotvec(-Om * h).as_matrix()
        num = (np.array(euler_zyx(R2.ravel(), 0)) - np.array(euler_zyx(R1.ravel(), 0))) / (2 * h)
        np.testing.assert_allclose(euler_rates(eta[0], eta[1], *Om), num, rtol=1e-5, atol=1e-6)


def test_default_presets_stabilise_hover():
    """Every eigenvalue of the sampled closed loop (dt = 10 ms) lies inside the unit circle."""
    lin = linearise_hover()
    assert lin.spectral_radius < 1.0
    assert lin.slowest_decay < 0.0


def test_paper_printed_gains_do_not_stabilise_hover():
    """§IV's gains read in SI units: a slow attitude loop lets a 1.2 rad/s mode grow at ~0.44 1/s."""
    lin = linearise_hover(control=paper_printed_control())
    assert lin.spectral_radius > 1.0
    assert lin.slowest_decay == pytest.approx(0.44, abs=0.05)


@pytest.mark.parametrize("wn, stable", [(15.0, False), (25.0, False), (40.0, True), (60.0, True)])
def test_attitude_loop_must_be_faster_than_the_highest_cable_mode(wn, stable):
    """The cable's highest mode is ~26.8 rad/s: slower attitude loops let it grow slowly."""
    att = AttitudeControlParams(kp=(wn**2, wn**2, 400.0), kd=(1.6 * wn, 1.6 * wn, 32.0),
                                ki=(wn**2 / 2, wn**2 / 2, 100.0))
    lin = linearise_hover(control=ControlParams(attitude=att), sim=SimConfig(dt=0.005))
    assert (lin.spectral_radius < 1.0) == stable, lin.spectral_radius


@pytest.mark.parametrize(
    "factory, key",
    [
        (lambda: PositionControlParams(lam=(0.8, -0.8, 1.0)), "control.position.lam"),
        (lambda: PositionControlParams(phi=(1.0, 1.0)), "control.position.phi"),
        (lambda: PositionControlParams(max_tilt=2.0), "control.position.max_tilt"),
        (lambda: AttitudeControlParams(kp=(0.0, 1.0, 1.0)), "control.attitude.kp"),
        (lambda: AttitudeControlParams(scaling="si"), "control.attitude.scaling"),
    ],
)
def test_bad_control_parameters_fail_with_the_key(factory, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        factory()
