"""kernel.fly's step as functions of one lane (kernel_lanes.py): the flight's locals in a named record.

:func:`begin` sets a lane's record, state row and arrays as ``fly`` initialises its locals; :func:`before_plant`
is ``fly``'s loop body from the fitness to the recording (the plant inputs out), :func:`after_plant` its
termination tests after the RK4 step, :func:`finish` its end (penalties, the FLIGHT_DTYPE record). The same
calls of steps.py in the same order with the same arithmetic as ``kernel.fly``, so a flight flown lane by lane
is bitwise the scalar kernel's (tests/sim/test_lanes.py). ``A``, a lane's arrays, and ``P``, the per-lane arrays
(a row a lane): (lead, F, integ, key_q, key_f, spd, work, hist, ref0, ref, key_c), as ``fly`` names them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .cbf import cbf_reach
from .control import control_step
from .obstacles import cull_speeds
from .plant_lanes import LANES
from .statuses import COLLISION, DIVERGED, PRUNED, REACHED, STUCK, SWING
from .steps import (
    advance_leader, advance_leader_paper, barrier, below_ground, clearance_culled, diverged, payload_position,
    final_cost, payload_speed, planner_rows, record_step, stuck_timer, swing_step, tilt_cosine, trapezoid,
)
from .tuned import cbf_gamma

# kernel.fly's per-flight locals, one record per lane
LANE_DTYPE = np.dtype([
    ("flight", np.int64), ("j", np.int64), ("i", np.int64), ("k", np.int64), ("steps", np.int64),
    ("status", np.int64), ("nrec", np.int64), ("slot", np.int64),
    ("J", np.float64), ("B", np.float64), ("prev_b", np.float64), ("swing_cost", np.float64),
    ("clear", np.float64), ("last_out", np.float64), ("swing", np.float64), ("cos_tilt_min", np.float64),
    ("peak_h", np.float64), ("peak_v", np.float64),
    ("path", np.float64), ("hold", np.float64), ("slow", np.float64), ("e", np.float64), ("prev_e", np.float64),
    ("prev_px", np.float64), ("prev_py", np.float64), ("prev_pz", np.float64), ("t", np.float64),
    ("e0", np.float64), ("T", np.float64), ("bound", np.float64), ("travel_q", np.float64),
    ("travel_f", np.float64), ("pqx", np.float64), ("pqy", np.float64), ("pfx", np.float64), ("pfy", np.float64),
    ("travel_c", np.float64), ("pcx", np.float64), ("pcy", np.float64), ("reach_c", np.float64),
])


@njit(cache=True, error_model="numpy")
def begin(ln, fl, N, S, A, gains, start, target, init, horizon, bound, slot, obs, n_obs, p):
    """Lane ``ln`` (its record, S its state row, A its arrays) starts flight ``fl`` (of the batch's ``gains``):
    kernel.fly's initial values."""
    lead, F, integ, key_q, key_f, spd, work, hist, ref0, ref, key_c = A
    j = fl // N
    i = fl - j * N
    T = horizon[j]
    st = start[j]
    ln.flight = fl
    ln.j = j
    ln.i = i
    ln.k = 0
    ln.steps = int(round(T / p.sim.dt))
    ln.status = REACHED
    ln.nrec = 0
    ln.slot = slot[j, i]
    S[:] = init[j]
    lead[:] = 0.0
    lead[0] = st[0]
    lead[1] = st[1]
    lead[2] = st[2]
    F[:] = 0.0
    integ[:] = 0.0
    work[:] = 0.0
    hist[:] = 0.0
    ref0[:] = 0.0
    ref0[0] = st[0]
    ref0[1] = st[1]
    ref0[2] = st[2]
    ref[:] = 0.0
    K = n_obs[j]
    spd[:K] = cull_speeds(obs[j, :K])
    key_q[:] = -np.inf
    key_f[:] = -np.inf
    key_c[:] = -np.inf
    tg = target[j]
    e0 = math.sqrt((tg[0] - st[0]) ** 2 + (tg[1] - st[1]) ** 2 + (tg[2] - st[2]) ** 2)
    ln.J = 0.0
    ln.B = 0.0
    ln.prev_b = 0.0
    ln.swing_cost = 0.0
    ln.clear = p.sim.clearance_cap
    ln.last_out = 0.0
    ln.swing = 0.0
    ln.cos_tilt_min = 1.0
    ln.peak_h = 0.0
    ln.peak_v = 1.0
    ln.path = 0.0
    ln.hold = 0.0
    ln.slow = 0.0
    ln.e = e0
    ln.prev_e = e0
    ln.prev_px = st[0]
    ln.prev_py = st[1]
    ln.prev_pz = st[2]
    ln.t = 0.0
    ln.e0 = e0
    ln.T = T
    ln.bound = bound[j, i]
    ln.travel_q = 0.0
    ln.travel_f = 0.0
    ln.pqx = S[0]
    ln.pqy = S[1]
    if p.leader.feedback == 1:
        ln.pfx = S[0]
        ln.pfy = S[1]
    else:
        ln.pfx = lead[0]
        ln.pfy = lead[1]
    ln.travel_c = 0.0
    ln.pcx = lead[0]
    ln.pcy = lead[1]
    lp = p.leader
    ln.reach_c = cbf_reach(obs[j, :K], lp, cbf_gamma(gains[i], lp)) if lp.cbf else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def before_plant(ln, l, s, lead, P, U, gains, p, obs, target, dist, rec, consts):
    """kernel.fly's step k up to the plant (fitness, barrier, metrics, failure tests, leader, control, recording)
    for lane l (record ``ln``, state ``s``, leader ``lead``); False if its flight ends at t = k dt, else True with
    the plant inputs in U[r * LANES + l], r = 0..6 (the lane plant's flat input). ``P``: the per-lane arrays, one
    row a lane (rows taken only where a step reads them; inlined into kernel_lanes._fly, compiled without reference
    counts, a row view costs nothing); ``dist`` and ``rec`` the flight's scenario's and the batch's, indexed here;
    ``consts``: :func:`steps.flight_consts`."""
    _, F2, integ2, key_q2, key_f2, spd2, work2, hist2, ref02, ref2, key_c2 = P
    spd = spd2[l]
    veh, sim, lp, cost = p.vehicle, p.sim, p.leader, p.cost
    n = veh.n
    iR = 6 + 6 * n
    dt = sim.dt
    margin = sim.collision_margin
    safe, swing_int, peak, reach, broad, paper_leader = consts
    k = ln.k
    t = k * dt
    ln.t = t
    px, py, pz = payload_position(s, veh)
    ex = target[0] - px
    ey = target[1] - py
    ez = target[2] - pz
    e = math.sqrt(ex * ex + ey * ey + ez * ez)
    J = ln.J
    if k > 0:
        J = trapezoid(J, dt, t, ln.prev_e, e)
        ln.path += math.sqrt((px - ln.prev_px) ** 2 + (py - ln.prev_py) ** 2 + (pz - ln.prev_pz) ** 2)
    ln.prev_e = e
    ln.e = e
    ln.prev_px = px
    ln.prev_py = py
    ln.prev_pz = pz
    if e > sim.settle_radius:
        ln.last_out = t
    sw, peak_h, peak_v = swing_step(s, px, py, pz, k, ln.swing, ln.peak_h, ln.peak_v, swing_int)
    ln.peak_h = peak_h
    ln.peak_v = peak_v
    ct = tilt_cosine(s, iR)
    grew = k == 0 or sw > ln.swing
    swing = sw if sw > ln.swing else ln.swing
    ln.swing = swing
    ln.cos_tilt_min = ct if ct < ln.cos_tilt_min else ln.cos_tilt_min
    ln.travel_q += abs(s[0] - ln.pqx) + abs(s[1] - ln.pqy)
    ln.pqx = s[0]
    ln.pqy = s[1]
    K = obs.shape[0]
    d = clearance_culled(obs, t, s, veh, max(ln.clear, reach), broad, key_q2[l], spd, ln.travel_q)
    clear = min(ln.clear, d)
    ln.clear = clear
    if safe:
        b = barrier(d, margin, cost.band)
        if swing_int:
            b += barrier(sim.swing_limit - sw, 0.0, cost.swing_band)
        if k > 0:
            ln.B += 0.5 * dt * (ln.prev_b + b)
            J += 0.5 * dt * cost.weight * (ln.prev_b + b)
        ln.prev_b = b
    ln.J = J
    if peak and grew and swing <= sim.swing_limit:
        ln.swing_cost = cost.swing_weight * barrier(sim.swing_limit - swing, 0.0, cost.swing_band)
    if clear < margin or (sim.ground and below_ground(s, veh, sim.ground_tolerance)):
        ln.status = COLLISION
    elif sw > sim.swing_limit:
        ln.status = SWING
    elif J + ln.swing_cost > ln.bound:
        ln.status = PRUNED
    if ln.status != REACHED or k == ln.steps:
        return False
    if lp.feedback == 1:
        fx_, fy_ = s[0], s[1]
    else:
        fx_, fy_ = lead[0], lead[1]
    ln.travel_f += abs(fx_ - ln.pfx) + abs(fy_ - ln.pfy)
    ln.pfx = fx_
    ln.pfy = fy_
    if paper_leader:
        lx, ly, lz, lvx, lvy, lvz, lax, lay, laz = advance_leader_paper(lead, F2[l], gains, obs, t, target, lp, dt, s,
                                                                         veh.cable_length, key_f2[l], spd, ln.travel_f)
    else:
        ln.travel_c += abs(lead[0] - ln.pcx) + abs(lead[1] - ln.pcy)
        ln.pcx = lead[0]
        ln.pcy = lead[1]
        lx, ly, lz, lvx, lvy, lvz, lax, lay, laz = advance_leader(lead, F2[l], gains, obs, t, target, lp, dt, s, veh, k,
                                                                   work2[l, :planner_rows(K, p)[0]], hist2[l], ref02[l],
                                                                   ref2[l], key_f2[l], spd, ln.travel_f, key_c2[l],
                                                                   ln.travel_c, ln.reach_c)
    j = ln.j
    ndist = dist.shape[1]
    di = k if k < ndist else ndist - 1
    f, tx, ty, tz, phi_d, theta_d = control_step(s, lx, ly, lz, lvx, lvy, lvz, lax, lay, laz, p.position,
                                                 p.attitude, veh, integ2[l], dt)
    tx += dist[j, di, 3]
    ty += dist[j, di, 4]
    tz += dist[j, di, 5]
    if ln.slot >= 0 and k % sim.record_stride == 0 and ln.nrec < rec.shape[1]:  # fly_batch: rec[slot] or no rows
        record_step(rec[ln.slot, ln.nrec], t, s, lx, ly, lz, lvx, lvy, lvz, f, tx, ty, tz, phi_d, theta_d, clear)
        ln.nrec += 1
    U[0 * LANES + l] = f
    U[1 * LANES + l] = tx
    U[2 * LANES + l] = ty
    U[3 * LANES + l] = tz
    U[4 * LANES + l] = dist[j, di, 0]
    U[5 * LANES + l] = dist[j, di, 1]
    U[6 * LANES + l] = dist[j, di, 2]
    return True


@njit(cache=True, error_model="numpy", inline="always")
def after_plant(ln, s, lead, p, target, cos_tilt):
    """kernel.fly's termination tests after the plant step (diverged, stuck, settled with J completed);
    False if the flight ends at t = (k + 1) dt, else True with k advanced."""
    veh, sim, lp = p.vehicle, p.sim, p.leader
    dt = sim.dt
    if diverged(s, sim, 6 + 6 * veh.n, cos_tilt):
        ln.status = DIVERGED
        ln.t = ln.t + dt
        return False
    slow = stuck_timer(lead, target, lp, ln.slow, dt)
    ln.slow = slow
    if slow >= lp.stuck_time:
        ln.status = STUCK
        ln.t = ln.t + dt
        return False
    if sim.early_stop and ln.e < sim.stop_radius and payload_speed(s, veh) < sim.stop_speed:
        ln.hold += dt
        if ln.hold >= sim.stop_hold:
            t = ln.t + dt
            ln.t = t
            px, py, pz = payload_position(s, veh)
            e = math.sqrt((target[0] - px) ** 2 + (target[1] - py) ** 2 + (target[2] - pz) ** 2)
            J = trapezoid(ln.J, dt, t, ln.prev_e, e)
            T = ln.T
            J += e * (T * T - t * t) / 2.0
            ln.J = J
            ln.prev_e = e
            return False
    else:
        ln.hold = 0.0
    ln.k += 1
    return True


@njit(cache=True, error_model="numpy")
def finish(ln, p, o):
    """kernel.fly's end: the failure and timeout penalties, the lane's FLIGHT_DTYPE record ``o``; the lane is empty."""
    J, status = final_cost(ln.J + ln.swing_cost, ln.status, ln.prev_e, ln.e0, ln.t, ln.T, p.sim, p.cost)
    t = ln.t
    prev_e = ln.prev_e
    o.J = J
    o.status = status
    o.t_end = t
    o.min_clearance = ln.clear
    o.settling_time = ln.last_out if status == REACHED else np.nan
    o.max_swing = ln.swing
    o.final_error = prev_e
    o.max_tilt = math.acos(ln.cos_tilt_min)
    o.n_rec = ln.nrec
    o.path_length = ln.path
    o.barrier = ln.B
    o.swing_cost = ln.swing_cost
    ln.flight = -1
