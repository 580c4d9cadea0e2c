"""Planner options beyond the paper (issue 20, docs/model.md §16): off = the paper's leader bitwise;
whole-body repulsion, the CBF filter on the leader, the ZV shaper at the cable's first mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pso_payload.sim.cbf import work_rows
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.leader import LeaderParams, force
from pso_payload.sim.obstacles import Obstacles, distances
from pso_payload.sim.plant import VehicleParams, hanging_state
from pso_payload.sim.planner import field, step
from pso_payload.sim.scenario import Scenario
from pso_payload.sim.shaper import pendulum_mode, zv_impulses

import options_reference
import planner_reference as ref


# --------------------------------------------------------------------------- off = today, bitwise


@pytest.mark.parametrize("planner", [None, LeaderParams(whole_body=False, cbf=False, shaper="none")],
                         ids=["default", "planner=paper"])
def test_default_and_paper_planner_are_todays_flights_bitwise(planner):
    stored = np.load(ref.STORED)
    got = ref.flights() if planner is None else ref.flights(planner=planner)
    assert sorted(got) == sorted(stored.files)
    for name in stored.files:
        assert np.array_equal(got[name], stored[name]), name


@pytest.mark.parametrize("kernel", ["lanes", "scalar"])
def test_the_options_flights_are_the_ones_stored_before_their_culls_bitwise(kernel):
    """Every planner option, in both kernels: every output and recorded trajectory equals the flights stored at
    e953ffa, before the obstacle culls of the whole-body field and the CBF filter (docs/model.md §15)."""
    stored = np.load(options_reference.STORED)
    got = options_reference.flights(kernel)
    assert sorted(got) == sorted(stored.files)
    for name in stored.files:
        assert np.array_equal(got[name], stored[name], equal_nan=got[name].dtype.kind == "f"), name


# --------------------------------------------------------------------------- whole-body clearance

VEH = VehicleParams()
OVERHANG = Obstacles.box((1.2, 0.0), (0.8, 2.0), z=(-10.0, -2.5))  # x in [0.4, 2], above z = -2.5 (z down)
LEADER = np.array([0.0, 0.0, -2.0])  # payload point 0.64 m from the box; the quadrotor, 0.75 m above, 0.4 m
TARGET = np.array([10.0, 0.0, -2.0])
GAINS = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])


def _nocull(obs: np.ndarray):
    """planner.field's obstacle-cull arguments that cull nothing (every key -inf: the exact field)."""
    return np.full(obs.shape[0], -np.inf), np.zeros(obs.shape[0]), 0.0


def _field(lp: LeaderParams, s: np.ndarray) -> np.ndarray:
    q = LEADER if lp.feedback == "leader" else s[:3] + np.array([0.0, 0.0, VEH.cable_length])
    obs = OVERHANG.packed()
    return np.array(field(q[0], q[1], q[2], TARGET, GAINS, obs, 0.0, lp.record(), s, VEH.record(), *_nocull(obs)))


@pytest.mark.parametrize("feedback", ["leader", "vehicle"])
def test_an_obstacle_near_the_quadrotor_is_felt_only_with_the_whole_body(feedback):
    s = hanging_state(VEH, LEADER - np.array([0.0, 0.0, VEH.cable_length]))  # the vehicle hangs under the leader
    point = LeaderParams(rho0=0.5, feedback=feedback)
    body = LeaderParams(rho0=0.5, feedback=feedback, whole_body=True)
    attraction = -GAINS[3:] * (LEADER - TARGET)
    np.testing.assert_allclose(_field(point, s), attraction, rtol=0, atol=1e-12)  # 0.64 m > rho0: not felt
    assert np.allclose(force(LEADER, TARGET, OVERHANG, 0.0, point, GAINS), attraction)
    fb = _field(body, s)
    # the quadrotor (0.4 m - 0.25 m radius = 0.15 m from the box face at x = 0.4) is pushed back along -x
    rho = 0.4 - VEH.body_radius
    a = 1.0 / rho - 1.0 / 0.5
    e = LEADER - TARGET
    rg = np.linalg.norm(e)  # eqs (16)-(18) with n = 1, grad rho = -e1 at the quadrotor
    want_x = attraction[0] + GAINS[0] * (-a / rho**2 * rg - 0.5 * a * a / rg * e[0])
    assert fb[0] == pytest.approx(want_x, rel=1e-9)
    assert fb[0] < attraction[0] - 10.0


def test_whole_body_equals_the_point_field_for_a_point_vehicle_far_below_overhangs():
    lp = LeaderParams(rho0=5.0, feedback="leader")
    tall = Obstacles.cylinder((3.0, 0.5), 1.0)
    tiny = VehicleParams(body_radius=1e-9, payload_radius=1e-9)
    s = hanging_state(tiny, LEADER - np.array([0.0, 0.0, tiny.cable_length]))
    f_body = field(*LEADER, TARGET, GAINS, tall.packed(), 0.0, LeaderParams(rho0=5.0, feedback="leader",
                                                                            whole_body=True).record(), s, tiny.record(),
                   *_nocull(tall.packed()))
    f_point = field(*LEADER, TARGET, GAINS, tall.packed(), 0.0, lp.record(), s, tiny.record(), *_nocull(tall.packed()))
    np.testing.assert_allclose(f_body, f_point, rtol=1e-6)  # a tall prism: every body point at the same distance


# --------------------------------------------------------------------------- CBF filter


def _hanging_clearance(obstacles: Obstacles, t: float, p: np.ndarray, veh=VEH) -> float:
    """min over the hanging body's points of (signed distance - radius), numpy (obstacles.distances)."""
    L = np.cumsum((0.0,) + veh.link_lengths)
    pts, radii = [p - [0, 0, veh.cable_length]], [veh.body_radius]
    for j, lj in enumerate(veh.link_lengths):
        for f in (0.5, 1.0):
            pts.append(p - [0, 0, veh.cable_length - L[j] - f * lj])
            radii.append(veh.payload_radius if (j == veh.n - 1 and f == 1.0) else 0.0)
    return float(np.min(distances(obstacles, t, np.array(pts))[:, 0] - np.array(radii)))


def _drive(obstacles, lp, start, target, steps, dt=0.01, k_att=2.0):
    """The leader alone under F = -k_att (r - r_t) (planner.step), from rest: positions (steps + 1, 3), speeds."""
    lead = np.zeros(6)
    lead[:3] = start
    work = np.zeros((work_rows(obstacles.n, VEH.n), 4))
    rec, veh, obs = lp.record(), VEH.record(), obstacles.packed()
    pos, speed = [lead[:3].copy()], []
    F = np.zeros(3)
    for k in range(steps):
        F[:] = -k_att * (lead[:3] - target)
        step(lead, F, rec, dt, obs, k * dt, veh, work)
        pos.append(lead[:3].copy())
        speed.append(np.linalg.norm(lead[3:]))
    return np.array(pos), np.array(speed)


CBF_TOL = 1e-9  # [m]: the discrete condition holds exactly for convex obstacles (cbf.py); this is rounding


def test_cbf_leader_driven_at_an_obstacle_never_comes_closer_than_the_margin():
    cyl = Obstacles.cylinder((10.0, 0.0), 1.0)
    lp = LeaderParams(cbf=True, cbf_gamma=1.0, cbf_margin=0.8)
    dt = 0.01
    pos, speed = _drive(cyl, lp, np.array([0.0, 0.0, -2.0]), np.array([20.0, 0.0, -2.0]), 2000, dt)
    h = np.array([_hanging_clearance(cyl, 0.0, p) for p in pos])
    assert h.min() >= lp.cbf_margin - CBF_TOL
    assert h.min() < lp.cbf_margin + 0.05  # it does come up to the margin (it was driven at it)
    # the discrete condition h(k+1) - m >= (1 - gamma dt) (h(k) - m) at every step
    assert np.all(h[1:] - lp.cbf_margin >= (1 - lp.cbf_gamma * dt) * (h[:-1] - lp.cbf_margin) - CBF_TOL)
    assert speed.max() == pytest.approx(lp.v_max)  # fast where there is room ...
    unfiltered, _ = _drive(cyl, LeaderParams(), np.array([0.0, 0.0, -2.0]), np.array([20.0, 0.0, -2.0]), 2000, dt)
    assert min(_hanging_clearance(cyl, 0.0, p) for p in unfiltered) < 0  # ... where the unfiltered leader crashes


def test_cbf_leader_passes_an_obstacle_beside_its_path_at_full_speed():
    side = Obstacles.cylinder((10.0, 5.0), 1.0)
    start, target = np.array([0.0, 0.0, -2.0]), np.array([20.0, 0.0, -2.0])
    on, s_on = _drive(side, LeaderParams(cbf=True), start, target, 1500)
    off, s_off = _drive(side, LeaderParams(), start, target, 1500)
    assert np.array_equal(on, off) and np.array_equal(s_on, s_off)  # never active: the same leader, bitwise
    assert s_on.max() == pytest.approx(3.0)


def test_cbf_leader_gives_way_to_a_moving_obstacle():
    dt = 0.01
    mover = Obstacles.cylinder((6.0, 0.0), 1.0, velocity=(-0.5, 0.0))  # comes at a leader holding its position
    lp = LeaderParams(cbf=True, cbf_gamma=1.0, cbf_margin=0.8)
    here = np.array([0.0, 0.0, -2.0])
    pos, _ = _drive(mover, lp, here, here, 2000, dt)
    t = np.arange(len(pos)) * dt
    h = np.array([_hanging_clearance(mover, tk, p) for tk, p in zip(t, pos)])
    assert h.min() >= lp.cbf_margin - CBF_TOL
    assert np.all(h[1:] - lp.cbf_margin >= (1 - lp.cbf_gamma * dt) * (h[:-1] - lp.cbf_margin) - CBF_TOL)
    assert pos[-1, 0] < -3.0  # it retreated in front of the obstacle
    static, _ = _drive(mover, LeaderParams(), here, here, 2000, dt)
    assert min(_hanging_clearance(mover, tk, p) for tk, p in zip(t, static)) < 0  # unfiltered: run over


def test_cbf_in_the_flight_kernel_keeps_the_leader_clear():
    sc = Scenario(name="pillar", start=np.array([0.0, 0.0, 0.0]), target=np.array([30.0, 0.0, -3.0]),
                  obstacles=Obstacles.cylinder((15.0, 0.3), 1.5), margin=0.5)
    from pso_payload.sim.sim_config import SimConfig

    lp = LeaderParams(cbf=True)
    res = simulate(sc, np.array([[0.001, 0.001, 0.001, 0.5, 0.5, 0.5]]), planner=lp, record=(0,),
                   sim=SimConfig(record_every=1))
    tr = res.trajectories[0]
    h = np.array([_hanging_clearance(sc.obstacles, tk, p) for tk, p in zip(tr.t, tr.leader_pos)])
    assert h.min() >= lp.cbf_margin - CBF_TOL
    off = simulate(sc, np.array([[0.001, 0.001, 0.001, 0.5, 0.5, 0.5]]), record=(0,))
    assert off.status_names[0] == "collision"  # the same gains without the filter fly into the pillar


# --------------------------------------------------------------------------- ZV shaper


def _beads_mode(veh: VehicleParams) -> float:
    """The first non-zero swing mode from the bead-string form (independent of shaper.pendulum_mode): horizontal
    positions y_0 (quadrotor) .. y_n (link masses), link j of tension T_j = g x (mass below it) pulls its ends
    together with stiffness T_j / l_j."""
    m = np.array((veh.m_q,) + veh.link_masses)
    T = veh.g * np.cumsum(np.array(veh.link_masses)[::-1])[::-1]
    K = np.zeros((veh.n + 1, veh.n + 1))
    for j in range(veh.n):
        k = T[j] / veh.link_lengths[j]
        K[j, j] += k
        K[j + 1, j + 1] += k
        K[j, j + 1] -= k
        K[j + 1, j] -= k
    w2 = np.sort(np.linalg.eigvals(K / m[:, None]).real)
    return float(np.sqrt(w2[1]))


@pytest.mark.parametrize("veh", [VehicleParams(), VehicleParams(link_masses=(0.3,), link_lengths=(0.8,)),
                                 VehicleParams(link_masses=(0.02, 0.03, 0.04, 0.05, 0.2),
                                               link_lengths=(0.1, 0.2, 0.15, 0.25, 0.3))])
def test_the_shaper_frequency_is_the_chains_first_eigenvalue(veh):
    assert pendulum_mode(veh) == pytest.approx(_beads_mode(veh), rel=1e-9)
    assert veh.swing_omega == pendulum_mode(veh)


def test_the_paper_vehicles_first_mode_is_4_435_rad_per_s():
    assert pendulum_mode(VehicleParams()) == pytest.approx(4.435, abs=5e-4)


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.2])
def test_zv_impulses_sum_to_one(zeta):
    times, amps = zv_impulses(4.435, zeta)
    assert amps.sum() == pytest.approx(1.0, abs=1e-15) and times[0] == 0.0
    assert times[1] == pytest.approx(math.pi / (4.435 * math.sqrt(1 - zeta**2)))


def _residual_swing(u: np.ndarray, omega: float, dt: float) -> float:
    """Amplitude of x - u_end after the input has settled, for x'' = -omega^2 (x - u), u zero-order held."""
    x, v = 0.0, 0.0
    c, s = math.cos(omega * dt), math.sin(omega * dt)
    for uk in u:  # exact step of the harmonic oscillator about uk
        e = x - uk
        x, v = uk + e * c + v / omega * s, -e * omega * s + v * c
    return math.hypot(x - u[-1], v / omega)


def test_zv_shaped_step_leaves_no_residual_swing():
    from pso_payload.sim.shaper import history_rows, shape

    omega, dt = pendulum_mode(VehicleParams()), 0.01
    n = 600
    raw = np.ones(n)  # a unit step in the reference at t = 0
    tau = math.pi / omega
    hist = np.zeros((history_rows(tau, dt), 9))
    init = np.zeros(9)
    shaped = np.empty(n)
    for k in range(n):
        r = np.zeros(9)
        r[0] = raw[k]
        shaped[k] = shape(hist, k, r, init, tau / dt)[0]
    assert _residual_swing(raw, omega, dt) == pytest.approx(1.0, rel=1e-6)
    assert _residual_swing(shaped, omega, dt) < 0.01  # ZOH and the fractional delay leave < 1 %
    assert shaped[0] == 0.5 and shaped[-1] == 1.0
