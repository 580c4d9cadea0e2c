"""The closed-loop flight (paper §III-§IV): :func:`fly` runs the named steps of steps.py every dt;
:func:`fly_batch` runs scenarios x particles in one parallel call.

Per step of dt (zero-order hold): fitness, clearance and the safety terms on the current state
-> IAPF leader -> sliding-mode + PID control -> RK4 plant step -> termination (diverged, stuck,
swing, pruned, settled). Every flight is independent and flies its own horizon T (sim_config.horizon_for).
Parameters arrive as one nested named record
(records.kernel_params: ``p.vehicle``, ``p.position``, ``p.attitude``, ``p.leader``, ``p.sim``,
``p.cost``); per-flight results go into a record of :data:`FLIGHT_DTYPE`, recorded steps into
records of :func:`record_dtype`.

Every kernel of the flight (here, steps, plant, leader, obstacles, the controllers) compiles with numba's
``error_model="numpy"``: no zero test guards each division (a zero divisor would give inf / nan instead of
raising ZeroDivisionError); for every nonzero divisor the results are bitwise the same (docs/model.md §15).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .cbf import cbf_reach
from .control import control_step
from .plant import plant_work, rk4_step
from .obstacles import cull_speeds
from .statuses import COLLISION, DIVERGED, PRUNED, REACHED, STUCK, SWING
from .steps import (
    advance_leader, advance_leader_paper, barrier, below_ground, clearance_culled, diverged, final_cost, flight_consts,
    payload_position, payload_speed, planner_rows, record_step, stuck_timer, swing_step, tilt_cosine, trapezoid,
)
from .tuned import cbf_gamma

# one row per flight
FLIGHT_DTYPE = np.dtype([
    ("J", np.float64),  # the cost (sim/cost.py: eq 24, + barriers for safe / delivery), penalised for failures (and for
    #                     a timeout under delivery) [m s^2]; a lower bound if pruned
    ("status", np.int64),  # code into statuses.STATUS
    ("t_end", np.float64),  # time the flight ended [s]
    ("min_clearance", np.float64),  # [m], capped at sim.clearance_cap
    ("settling_time", np.float64),  # last time |e| > settle_radius [s]; NaN if not settled
    ("max_swing", np.float64),  # [rad]
    ("final_error", np.float64),  # [m]
    ("max_tilt", np.float64),  # [rad]
    ("n_rec", np.int64),  # recorded rows
    ("path_length", np.float64),  # payload path length [m]
    ("barrier", np.float64),  # int b dt [s] (safe: clearance + swing, delivery: clearance; before the weight W)
    ("swing_cost", np.float64),  # delivery: swing_weight x b(peak swing) [m s^2] (in J); else 0
])


def record_dtype(n: int) -> np.dtype:
    """One recorded step of a flight with n links (state layout: plant.slices)."""
    return np.dtype([("t", np.float64), ("state", np.float64, (18 + 6 * n,)), ("leader", np.float64, (6,)),
                     ("thrust", np.float64), ("torque", np.float64, (3,)), ("attitude_des", np.float64, (2,)),
                     ("clearance", np.float64)])


# --------------------------------------------------------------------------- one flight


@njit(cache=True, error_model="numpy")
def fly(gains, p, obs, start, target, init, dist, T, bound, rec, out):
    """One closed-loop flight of ``gains`` [k_mx, k_my, k_mz, k_tx, k_ty, k_tz] with parameters ``p``
    (records.kernel_params) from the plant state ``init`` with the payload nominally at ``start``, for
    ``T`` seconds (its horizon); stops as soon as the running J exceeds ``bound`` (status pruned; inf =
    never). Fills the record ``out`` (FLIGHT_DTYPE) and the first rows of ``rec`` (record_dtype; may be
    empty). The running J (eq 24 + the barrier integral + the peak-swing term) never decreases."""
    veh, sim, lp, cost = p.vehicle, p.sim, p.leader, p.cost
    n = veh.n
    iR = 6 + 6 * n
    dt = sim.dt
    sub = p.substeps
    h = dt / sub  # the plant's step [s]
    steps = int(round(T / dt))
    s = init.copy()
    lead = np.zeros(6)
    lead[0] = start[0]
    lead[1] = start[1]
    lead[2] = start[2]
    F = np.zeros(3)
    # the planner options' work arrays (issue 20): CBF constraint rows, the ZV shaper's history
    cbf_rows, shaper_rows = planner_rows(obs.shape[0], p)
    work = np.zeros((cbf_rows, 4))
    hist = np.zeros((shaper_rows, 9))
    ref0 = np.zeros(9)
    ref0[0] = start[0]
    ref0[1] = start[1]
    ref0[2] = start[2]
    ref = np.zeros(9)
    integ = np.zeros(3)
    ws = plant_work(n)
    e0 = math.sqrt((target[0] - start[0]) ** 2 + (target[1] - start[1]) ** 2 + (target[2] - start[2]) ** 2)
    margin = sim.collision_margin
    cos_tilt = math.cos(sim.tilt_limit)
    safe, swing_int, peak, reach, broad, paper_leader = flight_consts(p)
    J = 0.0
    B = 0.0
    prev_b = 0.0
    swing_cost = 0.0  # delivery: swing_weight x b(peak swing so far), non-decreasing
    status = REACHED  # until a failure, or the horizon without settling (TIMEOUT, set at the end)
    clear = sim.clearance_cap
    last_out = 0.0
    swing = 0.0
    cos_tilt_min = 1.0  # the largest tilt is acos of the smallest cos(tilt) (taken at the end)
    peak_h, peak_v = 0.0, 1.0  # the swing legs (steps.swing_legs) of the running peak swing
    path = 0.0
    hold = 0.0
    slow = 0.0
    nrec = 0
    prev_e = e0
    prev_px, prev_py, prev_pz = start[0], start[1], start[2]
    t = 0.0
    ndist = dist.shape[0]
    # the obstacle cull (obstacles.cull_key): per obstacle its speed bound and the keys of the clearance's point
    # (the quadrotor) and the field's point, with the L1 path length of each point
    K = obs.shape[0]
    spd = cull_speeds(obs)
    key_q = np.full(K, -np.inf)
    key_f = np.full(K, -np.inf)
    travel_q = 0.0
    travel_f = 0.0
    pqx, pqy = s[0], s[1]
    fb = lp.feedback == 1
    pfx, pfy = (s[0], s[1]) if fb else (lead[0], lead[1])
    # the CBF filter's cull (planner options only): the leader point's keys and path, the flight's cbf_reach
    key_c = np.full(K, -np.inf)
    travel_c = 0.0
    pcx, pcy = lead[0], lead[1]
    reach_c = cbf_reach(obs, lp, cbf_gamma(gains, lp)) if lp.cbf else 0.0
    for k in range(steps + 1):
        t = k * dt
        # ---- fitness (eqs 24-25), safety barrier and flight metrics on the current state
        px, py, pz = payload_position(s, veh)
        ex = target[0] - px
        ey = target[1] - py
        ez = target[2] - pz
        e = math.sqrt(ex * ex + ey * ey + ez * ez)
        if k > 0:
            J = trapezoid(J, dt, t, prev_e, e)
            path += math.sqrt((px - prev_px) ** 2 + (py - prev_py) ** 2 + (pz - prev_pz) ** 2)
        prev_e = e
        prev_px, prev_py, prev_pz = px, py, pz
        if e > sim.settle_radius:
            last_out = t
        sw, peak_h, peak_v = swing_step(s, px, py, pz, k, swing, peak_h, peak_v, swing_int)
        ct = tilt_cosine(s, iR)
        grew = k == 0 or sw > swing  # the peak-swing term changes only when the running maximum does
        swing = sw if sw > swing else swing
        cos_tilt_min = ct if ct < cos_tilt_min else cos_tilt_min
        travel_q += abs(s[0] - pqx) + abs(s[1] - pqy)
        pqx, pqy = s[0], s[1]
        d = clearance_culled(obs, t, s, veh, max(clear, reach), broad, key_q, spd, travel_q)
        clear = min(clear, d)
        if safe:
            b = barrier(d, margin, cost.band)
            if swing_int:  # the swing limit is a cliff too: keep optima off it
                b += barrier(sim.swing_limit - sw, 0.0, cost.swing_band)
            if k > 0:
                B += 0.5 * dt * (prev_b + b)
                J += 0.5 * dt * cost.weight * (prev_b + b)
            prev_b = b
        if peak and grew and swing <= sim.swing_limit:  # beyond the limit the flight fails now; the last value stays
            swing_cost = cost.swing_weight * barrier(sim.swing_limit - swing, 0.0, cost.swing_band)
        if clear < margin or (sim.ground and below_ground(s, veh, sim.ground_tolerance)):
            status = COLLISION
        elif sw > sim.swing_limit:
            status = SWING
        elif J + swing_cost > bound:
            status = PRUNED
        if status != REACHED or k == steps:
            break
        # ---- leader, control, recording
        fx_, fy_ = (s[0], s[1]) if fb else (lead[0], lead[1])
        travel_f += abs(fx_ - pfx) + abs(fy_ - pfy)
        pfx, pfy = fx_, fy_
        if paper_leader:  # the same values as advance_leader with every option off, in a smaller loop
            lx, ly, lz, lvx, lvy, lvz, lax, lay, laz = advance_leader_paper(lead, F, gains, obs, t, target, lp, dt, s,
                                                                             veh.cable_length, key_f, spd, travel_f)
        else:
            travel_c += abs(lead[0] - pcx) + abs(lead[1] - pcy)
            pcx, pcy = lead[0], lead[1]
            lx, ly, lz, lvx, lvy, lvz, lax, lay, laz = advance_leader(lead, F, gains, obs, t, target, lp, dt, s, veh,
                                                                       k, work, hist, ref0, ref, key_f, spd, travel_f,
                                                                       key_c, travel_c, reach_c)
        di = k if k < ndist else ndist - 1
        f, tx, ty, tz, phi_d, theta_d = control_step(s, lx, ly, lz, lvx, lvy, lvz, lax, lay, laz, p.position,
                                                     p.attitude, veh, integ, dt)
        tx += dist[di, 3]
        ty += dist[di, 4]
        tz += dist[di, 5]
        if rec.shape[0] > 0 and k % sim.record_stride == 0 and nrec < rec.shape[0]:
            record_step(rec[nrec], t, s, lx, ly, lz, lvx, lvy, lvz, f, tx, ty, tz, phi_d, theta_d, clear)
            nrec += 1
        # ---- plant: p.substeps RK4 steps of dt / p.substeps with the inputs held (1 in every job: one step of dt)
        for _ in range(sub):
            rk4_step(s, f, tx, ty, tz, dist[di, 0], dist[di, 1], dist[di, 2], veh, h, ws)
        # ---- termination: diverged, stuck, settled (early stop)
        if diverged(s, sim, iR, cos_tilt):
            status = DIVERGED
            t = t + dt
            break
        slow = stuck_timer(lead, target, lp, slow, dt)
        if slow >= lp.stuck_time:
            status = STUCK
            t = t + dt
            break
        if sim.early_stop and e < sim.stop_radius and payload_speed(s, veh) < sim.stop_speed:
            hold += dt
            if hold >= sim.stop_hold:
                t = t + dt
                px, py, pz = payload_position(s, veh)
                e = math.sqrt((target[0] - px) ** 2 + (target[1] - py) ** 2 + (target[2] - pz) ** 2)
                J = trapezoid(J, dt, t, prev_e, e)
                J += e * (T * T - t * t) / 2.0  # the error is taken to stay for the rest of T
                prev_e = e
                break
        else:
            hold = 0.0
    J, status = final_cost(J + swing_cost, status, prev_e, e0, t, T, sim, cost)  # swing_cost 0 unless delivery
    out.J = J
    out.status = status
    out.t_end = t
    out.min_clearance = clear
    out.settling_time = last_out if status == REACHED else np.nan
    out.max_swing = swing
    out.final_error = prev_e
    out.max_tilt = math.acos(cos_tilt_min)
    out.n_rec = nrec
    out.path_length = path
    out.barrier = B
    out.swing_cost = swing_cost


@njit(cache=True, parallel=True, error_model="numpy")
def fly_batch(gains, params, obs, n_obs, start, target, init, dist, horizon, bound, slot, rec, out):
    """Scenarios x particles in one parallel loop: flight (j, i) flies ``gains[i]`` on scenario j.

    gains (N, 6); params (1,) records.kernel_params; per scenario j: obs[j, :n_obs[j]] obstacles,
    start[j], target[j] (3,), init[j] the initial plant state, dist[j] (T, 6) [F_dis, tau_dis] per
    step (T = 1: constant), horizon[j] its horizon [s]; bound (S, N) pruning bounds (inf = none); flight (j, i)
    records into rec[slot[j, i]] if slot[j, i] >= 0; out (S, N) FLIGHT_DTYPE.
    """
    S = start.shape[0]
    N = gains.shape[0]
    for f in prange(S * N):
        j = f // N
        i = f - j * N
        if slot[j, i] >= 0:
            fly(gains[i], params[0], obs[j, :n_obs[j]], start[j], target[j], init[j], dist[j], horizon[j],
                bound[j, i], rec[slot[j, i]], out[j, i])
        else:
            fly(gains[i], params[0], obs[j, :n_obs[j]], start[j], target[j], init[j], dist[j], horizon[j],
                bound[j, i], rec[0, :0], out[j, i])
