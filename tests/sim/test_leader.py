"""IAPF virtual leader (paper §III.A.1, eqs 13-19)."""

import math

import numpy as np
import pytest

from pso_payload.sim.leader import LeaderParams, force, leader_step, potential
from pso_payload.sim.obstacles import Obstacles, distances

TARGET = np.array([20.0, 0.0, -10.0])
OBS = Obstacles.concat(Obstacles.box((10.0, 0.0), (1.5, 2.0)), Obstacles.cylinder((10.0, 8.0), 1.5))
GAINS = np.array([0.3, 0.5, 0.7, 0.02, 0.03, 0.04])


def numeric_force(p, params, gains, obstacles=OBS, target=TARGET, h=1e-6):
    """-grad(U_att) + k_m * (-grad U_rep) by central differences."""
    F = np.zeros(3)
    for a in range(3):
        d = np.zeros(3)
        d[a] = h
        ua_p, ur_p = potential(p + d, target, obstacles, 0.0, params, gains)
        ua_m, ur_m = potential(p - d, target, obstacles, 0.0, params, gains)
        F[a] = -(ua_p - ua_m)[0] / (2 * h) - gains[a] * (ur_p - ur_m)[0] / (2 * h)
    return F


@pytest.mark.parametrize("n_exp", [0.0, 0.5, 1.0, 2.0])
def test_force_is_minus_the_gradient_of_the_potential(n_exp):
    params = LeaderParams(n_exp=n_exp, rho0=4.0)
    rng = np.random.default_rng(0)
    checked = 0
    while checked < 25:
        p = np.array([rng.uniform(6, 14), rng.uniform(-5, 11), rng.uniform(-20, -1)])
        d = distances(OBS, 0.0, p[None])[0]
        # stay off the medial axes / edges where the distance is not differentiable
        if d.min() < 0.2 or d.min() > 4.0 or np.sort(d)[1] - d.min() < 0.1:
            continue
        F = force(p, TARGET, OBS, 0.0, params, GAINS)
        np.testing.assert_allclose(F, numeric_force(p, params, GAINS), rtol=1e-5, atol=1e-7)
        checked += 1


def test_no_repulsion_beyond_rho0():
    params = LeaderParams(rho0=3.0)
    p = np.array([10.0, -5.5, -5.0])  # 3.5 m from the box face
    F = force(p, TARGET, OBS, 0.0, params, GAINS)
    np.testing.assert_allclose(F, -GAINS[3:] * (p - TARGET), rtol=1e-14)


@pytest.mark.parametrize("n_exp", [0.0, 1.0, 2.0])
def test_repulsion_pushes_away_from_the_obstacle(n_exp):
    params = LeaderParams(rho0=4.0, n_exp=n_exp)
    for p, outward in [((7.5, 0.0, -5.0), (-1, 0, 0)), ((10.0, -3.0, -5.0), (0, -1, 0)), ((10.0, 10.5, -5.0), (0, 1, 0))]:
        p = np.array(p)
        F = force(p, TARGET, OBS, 0.0, params, GAINS)
        F_rep = F + GAINS[3:] * (p - TARGET)
        assert np.dot(F_rep, outward) > 0


@pytest.mark.parametrize("n_exp", [0.5, 1.0, 2.0])
def test_goal_stays_an_equilibrium_with_an_obstacle_near_it(n_exp):
    """Ge & Cui's factor rho_g^n: with n > 0 the repulsion vanishes at the goal."""
    obs = Obstacles.box((TARGET[0] - 2.5, 0.0), (1.0, 1.0))  # 1.5 m from the goal, inside rho0
    params = LeaderParams(rho0=4.0, n_exp=n_exp)
    np.testing.assert_allclose(force(TARGET, TARGET, obs, 0.0, params, GAINS), 0.0, atol=1e-12)
    # and it attracts: near the goal the force points back to it
    for d in np.eye(3):
        for sgn in (1, -1):
            p = TARGET + 0.05 * sgn * d
            assert np.dot(force(p, TARGET, obs, 0.0, params, GAINS), p - TARGET) < 0


def test_without_goal_factor_the_goal_is_not_an_equilibrium():
    obs = Obstacles.box((TARGET[0] - 2.5, 0.0), (1.0, 1.0))
    F = force(TARGET, TARGET, obs, 0.0, LeaderParams(rho0=4.0, n_exp=0.0), GAINS)
    assert F[0] > 0.01  # pushed off the goal (the GNRON problem that n > 0 fixes)


def run_leader(params, steps=6000, dt=0.01, gains=(0.0, 0.0, 0.0, 0.2, 0.2, 0.2)):
    lead = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    lp = params.record()
    tgt = np.array([10.0, 0.0, 0.0])
    g = np.asarray(gains, float)
    speeds, accs, dist = [], [], []
    for _ in range(steps):
        F = -g[3:] * (lead[:3] - tgt)
        a = leader_step(lead, F, lp, dt)
        speeds.append(np.linalg.norm(lead[3:]))
        accs.append(np.linalg.norm(a))
        dist.append(np.linalg.norm(lead[:3] - tgt))
    return np.array(speeds), np.array(accs), np.array(dist)


def test_printed_leader_never_settles():
    """Eq (19) as printed, r'' = F: an undamped oscillator about the goal."""
    printed = LeaderParams(damping=0.0, v_max=math.inf, a_max=math.inf)
    _, _, dist = run_leader(printed)
    assert dist[-1000:].max() > 5.0  # still swinging 10 m wide after 60 s


def test_damped_leader_settles_and_respects_its_limits():
    params = LeaderParams(damping=1.0, v_max=1.5, a_max=0.8)
    speeds, accs, dist = run_leader(params)
    assert speeds.max() <= 1.5 + 1e-12
    assert accs.max() <= 0.8 + 1e-9
    assert dist[-1] < 1e-3


@pytest.mark.parametrize(
    "kwargs, key",
    [({"n_exp": 3.0}, "planner.n_exp"), ({"rho0": 0.0}, "planner.rho0"), ({"damping": -1.0}, "planner.damping"),
     ({"v_max": -1.0}, "planner.v_max"), ({"rho_min": 6.0}, "planner.rho_min")],
)
def test_bad_leader_parameters_fail_with_the_key(kwargs, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        LeaderParams(**kwargs)
