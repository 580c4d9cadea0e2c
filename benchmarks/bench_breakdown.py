"""Where one closed-loop step's time goes (issue 21): run with

    python -m pytest benchmarks/bench_breakdown.py --benchmark-only -s

Default settings, the 50 gain vectors of bench_closed_loop.py on `paper`, 1 numba thread (per core).
The total is the whole step: ``closed_loop.simulate`` of the batch, wall time per particle-step, with the lane
kernel (the default: kernel_lanes.fly_lanes, the plant of 16 flights one vectorised call) and the scalar one
(``kernel.fly_batch``, the reference). The plant is timed both ways: plant.rk4_step from each state, and
plant_lanes.rk4_lanes_3 on the same states 16 at a time (per state); the rest is by difference from each
kernel's total with its own plant. The parts are kernel.fly's named steps, each timed alone in a numba loop over
realistic states: every 5th step of the batch's own 50 flights, captured by flying them once with
recording. What no part holds (kernel.fly's loop, its branches and inline arithmetic: the error
norm, path length, early-stop and termination tests, and fly_batch's parallel loop) is the rest,
by difference. All take turns in each of 9 rounds (medians), so that a change in the machine's
load affects them alike. A step timed alone is not exactly what it costs inside the kernel, where
LLVM inlines and schedules the steps together: the shares are a guide to where the time goes (the
rest can come out slightly negative), the total is the measurement. The field and the clearance run with
kernel.fly's obstacle cull (obstacles.cull_key), its keys carried along each flight's captured states.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time

import numba
import numpy as np
from numba import njit

from pso_payload.sim.obstacles import cull_speeds
from pso_payload.sim.closed_loop import Setup, pack, simulate
from pso_payload.sim.control import control_step
from pso_payload.sim.kernel import FLIGHT_DTYPE, fly_batch, record_dtype
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.leader import iapf_force_culled
from pso_payload.sim.plant import plant_work, rk4_step
from pso_payload.sim.plant_lanes import LANES, rk4_lanes_3
from pso_payload.sim.steps import (
    advance_leader, advance_leader_paper, barrier, below_ground, clearance_culled, diverged, flight_consts,
    payload_position, record_step, stuck_timer, swing_legs, tilt_cosine, trapezoid,
)

SCENARIO = make_layout("paper")
GAINS = np.random.default_rng(0).uniform(0.001, 1.0, (50, 6))  # = bench_closed_loop.GAINS
STRIDE = 5  # capture every 5th step of each flight
ROUNDS = 9


def capture(setup: Setup):
    """The states of the batch's flights: (S state, L leader, U thrust+torque, T time, C running clearance,
    P particle index), one row per captured step, and the number of particle-steps flown."""
    cap = dataclasses.replace(setup, sim=dataclasses.replace(setup.sim, record_every=STRIDE))  # the same flights
    packed = pack(SCENARIO, cap)
    n = len(GAINS)
    rec = np.zeros((n, cap.sim.steps // cap.sim.record_stride + 2), dtype=record_dtype(cap.vehicle.n))
    out = np.zeros((1, n), dtype=FLIGHT_DTYPE)
    fly_batch(GAINS, cap.params(), packed.obstacles, packed.n_obstacles, packed.start, packed.target, packed.init,
              packed.dist, packed.horizon, np.full((1, n), np.inf), np.arange(n).reshape(1, n), rec, out)
    rows = np.concatenate([rec[i, : out["n_rec"][0, i]] for i in range(n)])
    P = np.concatenate([np.full(out["n_rec"][0, i], i) for i in range(n)])
    U = np.column_stack([rows["thrust"], rows["torque"]])
    return rows["state"].copy(), rows["leader"].copy(), U, rows["t"].copy(), rows["clearance"].copy(), P


@njit
def rk4_loop(S, U, p, reps, step):
    """Plant: rk4_step from each state (``step`` False: the same loop without it, the baseline)."""
    veh = p.vehicle
    ws = plant_work(veh.n)
    s = np.empty(S.shape[1])
    acc = 0.0
    for _ in range(reps):
        for i in range(S.shape[0]):
            s[:] = S[i]
            if step:
                rk4_step(s, U[i, 0], U[i, 1], U[i, 2], U[i, 3], 0.0, 0.0, 0.0, veh, p.sim.dt, ws)
            acc += s[0]
    return acc


@njit
def rk4_lanes_loop(S, U, p, reps, step):
    """Plant in lanes: rk4_lanes_3 on the states LANES at a time (``step`` False: the same packing without it)."""
    veh = p.vehicle
    m = S.shape[1]
    X = np.zeros(m * LANES)
    Y = np.zeros(m * LANES)
    Uf = np.zeros(7 * LANES)
    acc = 0.0
    for _ in range(reps):
        for b in range(0, S.shape[0] - LANES + 1, LANES):
            for j in range(m):
                for l in range(LANES):
                    X[j * LANES + l] = S[b + l, j]
            for r in range(4):
                for l in range(LANES):
                    Uf[r * LANES + l] = U[b + l, r]
            if step:
                rk4_lanes_3(X, Uf, veh, p.sim.dt, Y, LANES)
            else:
                Y[:] = X
            acc += Y[0]
    return acc


@njit
def _cull_state(obs):
    """The obstacle cull's per-flight state as kernel.fly holds it: speed bounds and keys (obstacles.cull_key)."""
    K = obs.shape[0]
    spd = cull_speeds(obs)
    return spd, np.full(K, -np.inf)


@njit
def leader_loop(S, L, T, P, gains, obs, target, p, reps, field_only):
    """Leader: what the kernels fly, steps.advance_leader_paper where every planner option is off (the default) and
    steps.advance_leader otherwise (IAPF field with the cull + leader step), or the field alone (iapf_force_culled at
    the same point). The cull's keys start afresh with each flight's captured states and the field point's L1 path over
    them (every 5th step: the cull skips a little less than in the kernel)."""
    lp = p.leader
    cable = p.vehicle.cable_length
    lead = np.empty(6)
    F = np.zeros(3)
    A = np.empty((S.shape[0], 3))
    work = np.zeros((0, 4))  # the paper's leader: no CBF rows, no shaper history
    hist = np.zeros((0, 9))
    ref0 = np.zeros(9)
    ref = np.zeros(9)
    spd, key = _cull_state(obs)
    key_c = key.copy()  # the CBF filter's keys (planner options only; refreshed with the field's)
    reach_c = 0.0  # its cbf_reach: no CBF rows here (the paper's leader)
    paper_leader = flight_consts(p)[5]  # as kernel.fly picks its leader step
    acc = 0.0
    for _ in range(reps):
        travel = 0.0
        px = py = 0.0
        for i in range(S.shape[0]):
            s = S[i]
            qx, qy = (s[0], s[1]) if lp.feedback == 1 else (L[i, 0], L[i, 1])
            if i == 0 or P[i] != P[i - 1]:
                key[:] = -np.inf
                key_c[:] = -np.inf
                travel = 0.0
            else:
                travel += abs(qx - px) + abs(qy - py)
            px, py = qx, qy
            if field_only:
                if lp.feedback == 1:
                    fx, fy, fz = iapf_force_culled(s[0], s[1], s[2] + cable, target[0], target[1], target[2],
                                                   gains[P[i]], obs, T[i], lp, key, spd, travel)
                else:
                    fx, fy, fz = iapf_force_culled(L[i, 0], L[i, 1], L[i, 2], target[0], target[1], target[2],
                                                   gains[P[i]], obs, T[i], lp, key, spd, travel)
                acc += fx + fy + fz
            else:
                lead[:] = L[i]
                if paper_leader:
                    r = advance_leader_paper(lead, F, gains[P[i]], obs, T[i], target, lp, p.sim.dt, s, cable, key, spd,
                                             travel)
                else:
                    r = advance_leader(lead, F, gains[P[i]], obs, T[i], target, lp, p.sim.dt, s, p.vehicle, 0, work,
                                       hist, ref0, ref, key, spd, travel, key_c, travel, reach_c)
                A[i, 0], A[i, 1], A[i, 2] = r[6], r[7], r[8]
                acc += r[6]
    return acc, A


@njit
def control_loop(S, L, A, p, reps):
    """Position (sliding mode) and attitude (PID) control: control_step."""
    integ = np.zeros(3)
    acc = 0.0
    for _ in range(reps):
        for i in range(S.shape[0]):
            f, tx, ty, tz, phi_d, theta_d = control_step(S[i], L[i, 0], L[i, 1], L[i, 2], L[i, 3], L[i, 4], L[i, 5],
                                                         A[i, 0], A[i, 1], A[i, 2], p.position, p.attitude,
                                                         p.vehicle, integ, p.sim.dt)
            acc += f + tx
    return acc


@njit
def collision_loop(S, T, C, SW, P, obs, p, reps):
    """Collision and clearance: clearance_culled (cut off as in kernel.fly; the cull's keys as in leader_loop),
    the barriers, below_ground."""
    veh, sim, cost = p.vehicle, p.sim, p.cost
    margin = sim.collision_margin
    safe, swing_int, _, reach, broad, _ = flight_consts(p)  # as kernel.fly derives them
    spd, key = _cull_state(obs)
    acc = 0.0
    for _ in range(reps):
        travel = 0.0
        for i in range(S.shape[0]):
            s = S[i]
            if i == 0 or P[i] != P[i - 1]:
                key[:] = -np.inf
                travel = 0.0
            else:
                travel += abs(s[0] - S[i - 1, 0]) + abs(s[1] - S[i - 1, 1])
            d = clearance_culled(obs, T[i], s, veh, max(C[i], reach), broad, key, spd, travel)
            if safe:
                d += barrier(d, margin, cost.band)
                if swing_int:
                    d += barrier(sim.swing_limit - SW[i], 0.0, cost.swing_band)
            if sim.ground and below_ground(s, veh, sim.ground_tolerance):
                d += 1.0
            acc += d
    return acc


@njit
def bookkeeping_loop(S, L, T, target, p, reps):
    """Metrics and termination: payload_position, trapezoid (eq 24), swing_legs + atan2, tilt_cosine, diverged, stuck_timer.
    Also returns the swing of every state (collision_loop's swing barrier)."""
    veh, sim, lp = p.vehicle, p.sim, p.leader
    iR = 6 + 6 * veh.n
    cos_tilt = math.cos(sim.tilt_limit)
    SW = np.empty(S.shape[0])
    J = 0.0
    prev_e = 0.0
    slow = 0.0
    for _ in range(reps):
        for i in range(S.shape[0]):
            s = S[i]
            px, py, pz = payload_position(s, veh)
            e = math.sqrt((target[0] - px) ** 2 + (target[1] - py) ** 2 + (target[2] - pz) ** 2)
            J = trapezoid(J, sim.dt, T[i], prev_e, e)
            prev_e = e
            sh, sv = swing_legs(s, px, py, pz)
            SW[i] = math.atan2(sh, sv)
            J += 0.0 * tilt_cosine(s, iR)  # used, so LLVM cannot drop it (0 x NaN or inf is not 0: no folding)
            if diverged(s, sim, iR, cos_tilt):
                J += 1.0
            slow = stuck_timer(L[i], target, lp, slow, sim.dt)
    return J + slow, SW


@njit
def record_loop(rec, S, L, U, T, C, reps):
    """Recording: record_step into the row rec[0] (only recorded flights do it; none in a fitness batch)."""
    for _ in range(reps):
        for i in range(S.shape[0]):
            record_step(rec[0], T[i], S[i], L[i, 0], L[i, 1], L[i, 2], L[i, 3], L[i, 4], L[i, 5], U[i, 0], U[i, 1],
                        U[i, 2], U[i, 3], 0.0, 0.0, C[i])
    return rec[0].t


def interleaved(runs: dict, rounds: int = ROUNDS) -> dict[str, float]:
    """Median wall time [ns] of each ``runs[name]()`` over ``rounds``, the runs taking turns within each round
    (so that a change in the machine's load affects every part alike); each is run once before, to compile."""
    for run in runs.values():
        run()
    times: dict[str, list[int]] = {name: [] for name in runs}
    for _ in range(rounds):
        for name, run in runs.items():
            t0 = time.perf_counter_ns()
            run()
            times[name].append(time.perf_counter_ns() - t0)
    return {name: float(np.median(t)) for name, t in times.items()}


RK4, LEADER, FIELD = "plant RK4 (plant.rk4_step)", "IAPF field + leader step (steps.advance_leader_paper)", \
    "  of which the obstacle field (leader.iapf_force_culled)"
CONTROL = "position + attitude control (control.control_step)"
COLLISION = "collision and clearance (clearance_culled, barrier, below_ground)"
BOOKKEEPING = "bookkeeping (payload_position, trapezoid, swing_legs, tilt_cosine, diverged, stuck_timer)"
REST = "rest of kernel.fly: loop, branches, inline arithmetic (by difference)"
TOTAL = "total: one closed-loop step, scalar kernel (simulate -> kernel.fly_batch)"
RK4_LANES = "plant RK4 in lanes (plant_lanes.rk4_lanes_3, per flight)"
REST_LANES = "rest of the lane kernel: its loop, lane records, row views (by difference)"
TOTAL_LANES = "total: one closed-loop step, lane kernel (simulate -> kernel_lanes.fly_lanes)"
RECORD = "recording one row (steps.record_step; only recorded flights, none in a fitness batch)"


def breakdown(setup: Setup, reps: int = 2) -> tuple[dict[str, float], int, float]:
    """ns per particle-step of the whole step and of each part (RECORD: per recorded row), the number of
    captured states, the particle-steps of one batch."""
    S, L, U, T, C, P = capture(setup)
    packed = pack(SCENARIO, setup)
    p = setup.params()[0]
    obs, target = packed.obstacles[0, : packed.n_obstacles[0]], packed.target[0]
    _, A = leader_loop(S, L, T, P, GAINS, obs, target, p, 1, False)  # the leader's accelerations: control's input
    _, SW = bookkeeping_loop(S, L, T, target, p, 1)  # the swing angles: the swing barrier's input
    rec = np.zeros(1, dtype=record_dtype(setup.vehicle.n))
    res = simulate(SCENARIO, GAINS, setup=setup, packed=packed)
    steps = float(np.sum(np.round(res.t_end / setup.sim.dt)))
    ns = interleaved({
        TOTAL: lambda: simulate(SCENARIO, GAINS, setup=setup, packed=packed, kernel="scalar"),
        TOTAL_LANES: lambda: simulate(SCENARIO, GAINS, setup=setup, packed=packed, kernel="lanes"),
        "baseline": lambda: rk4_loop(S, U, p, reps, False),
        RK4: lambda: rk4_loop(S, U, p, reps, True),
        "lanes baseline": lambda: rk4_lanes_loop(S, U, p, reps, False),
        RK4_LANES: lambda: rk4_lanes_loop(S, U, p, reps, True),
        LEADER: lambda: leader_loop(S, L, T, P, GAINS, obs, target, p, reps, False),
        FIELD: lambda: leader_loop(S, L, T, P, GAINS, obs, target, p, reps, True),
        CONTROL: lambda: control_loop(S, L, A, p, reps),
        COLLISION: lambda: collision_loop(S, T, C, SW, P, obs, p, reps),
        BOOKKEEPING: lambda: bookkeeping_loop(S, L, T, target, p, reps),
        RECORD: lambda: record_loop(rec, S, L, U, T, C, reps),
    })
    calls = reps * S.shape[0]
    out = {name: v / calls for name, v in ns.items()}
    out[RK4_LANES] = (ns[RK4_LANES] - ns["lanes baseline"]) / (reps * (S.shape[0] // LANES * LANES))
    out.pop("lanes baseline")
    out[TOTAL] = ns[TOTAL] / steps
    out[TOTAL_LANES] = ns[TOTAL_LANES] / steps
    out[RK4] -= out.pop("baseline")  # the state copy is not part of the step
    others = sum(out[k] for k in (LEADER, CONTROL, COLLISION, BOOKKEEPING))
    out[REST] = out[TOTAL] - out[RK4] - others
    out[REST_LANES] = out[TOTAL_LANES] - out[RK4_LANES] - others
    return out, S.shape[0], steps


def table(ns: dict[str, float], states: int, steps: float) -> str:
    names = (RK4, LEADER, FIELD, CONTROL, COLLISION, BOOKKEEPING, REST, TOTAL)
    lanes = (RK4_LANES, LEADER, FIELD, CONTROL, COLLISION, BOOKKEEPING, REST_LANES, TOTAL_LANES)
    width = max(len(k) for k in names + lanes)
    lines = [f"one closed-loop step, default settings, 50 gain vectors on 'paper', 1 numba thread ({steps:.0f} "
             f"particle-steps a batch; the parts timed alone over {states} states of its flights)"]
    for total, rows in ((TOTAL, names), (TOTAL_LANES, lanes)):
        lines.append(f"{'part':<{width}}  {'ns/step':>8}  {'share':>6}")
        lines += [f"{k:<{width}}  {ns[k]:8.1f}  {100 * ns[k] / ns[total]:5.1f} %" for k in rows]
    lines.append(f"lane kernel over scalar kernel: {ns[TOTAL] / ns[TOTAL_LANES]:.2f}x; plant in lanes over rk4_step: "
                 f"{ns[RK4] / ns[RK4_LANES]:.2f}x")
    lines.append(f"{RECORD}: {ns[RECORD]:.1f} ns")
    lines.append("load average (1, 5, 15 min) after the run: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    return "\n".join(lines)


def test_breakdown(benchmark):
    setup = Setup()
    prev = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        ns, states, steps = benchmark.pedantic(breakdown, args=(setup,), rounds=1, iterations=1)
    finally:
        numba.set_num_threads(prev)
    benchmark.extra_info.update(ns_per_step=ns, states=states, particle_steps=steps)
    print("\n" + table(ns, states, steps))
