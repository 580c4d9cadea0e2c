"""The closed-loop flight as a sequence of named numba steps (paper §III-§IV).

Per step of dt (zero-order hold): fitness and clearance on the current state -> IAPF leader ->
sliding-mode + PID control -> RK4 plant step -> termination (diverged, stuck, settled).
:func:`fly` runs one flight; :func:`fly_batch` runs a swarm in parallel (``prange``), each
particle independent. Parameters arrive as one nested named record (records.params_dtype:
``p.vehicle``, ``p.position``, ``p.attitude``, ``p.leader``, ``p.sim``); per-flight results go into a record of :data:`FLIGHT_DTYPE`, recorded steps into
records of :func:`record_dtype`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .control import control_step
from .leader import iapf_force, leader_step
from .obstacles import lower_bound, segment_distance, signed_distance
from .plant import plant_work, rk4_step
from .settings import COLLISION, DIVERGED, REACHED, STUCK, TIMEOUT

# one row per flight
FLIGHT_DTYPE = np.dtype([
    ("J", np.float64),  # fitness, eq (24), penalised for failures [m s^2]
    ("status", np.int64),  # code into settings.STATUS
    ("t_end", np.float64),  # time the flight ended [s]
    ("min_clearance", np.float64),  # [m], capped at sim.clearance_cap
    ("settling_time", np.float64),  # last time |e| > settle_radius [s]; NaN if not settled
    ("max_swing", np.float64),  # [rad]
    ("final_error", np.float64),  # [m]
    ("max_tilt", np.float64),  # [rad]
    ("n_rec", np.int64),  # recorded rows
    ("path_length", np.float64),  # payload path length [m]
])


def record_dtype(n: int) -> np.dtype:
    """One recorded step of a flight with n links (state layout: plant.slices)."""
    return np.dtype([("t", np.float64), ("state", np.float64, (18 + 6 * n,)), ("leader", np.float64, (6,)),
                     ("thrust", np.float64), ("torque", np.float64, (3,)), ("attitude_des", np.float64, (2,)),
                     ("clearance", np.float64)])


# --------------------------------------------------------------------------- steps


@njit(cache=True)
def payload_position(s, veh):
    """Payload (last link mass) position x + sum_i l_i q_i [m]."""
    x = s[0]
    y = s[1]
    z = s[2]
    lengths = veh.link_lengths
    for i in range(veh.n):
        li = lengths[i]
        x += li * s[6 + 3 * i]
        y += li * s[7 + 3 * i]
        z += li * s[8 + 3 * i]
    return x, y, z


@njit(cache=True)
def payload_speed(s, veh):
    """|v + sum_i l_i omega_i x q_i| [m/s] from the plant velocities."""
    n = veh.n
    vx_ = s[3]
    vy_ = s[4]
    vz_ = s[5]
    lengths = veh.link_lengths
    for i in range(n):
        li = lengths[i]
        wx, wy, wz = s[6 + 3 * n + 3 * i], s[7 + 3 * n + 3 * i], s[8 + 3 * n + 3 * i]
        qx, qy, qz = s[6 + 3 * i], s[7 + 3 * i], s[8 + 3 * i]
        vx_ += li * (wy * qz - wz * qy)
        vy_ += li * (wz * qx - wx * qz)
        vz_ += li * (wx * qy - wy * qx)
    return math.sqrt(vx_ * vx_ + vy_ * vy_ + vz_ * vz_)


@njit(cache=True)
def initial_state(start, veh):
    """Hover-at-rest state with the payload at ``start``: cable straight down, level, still."""
    n = veh.n
    s = np.zeros(18 + 6 * n)
    s[0] = start[0]
    s[1] = start[1]
    s[2] = start[2] - veh.cable_length
    for i in range(n):
        s[8 + 3 * i] = 1.0
    iR = 6 + 6 * n
    s[iR] = 1.0
    s[iR + 4] = 1.0
    s[iR + 8] = 1.0
    return s


@njit(cache=True)
def swing_and_tilt(s, px, py, pz, iR):
    """Swing (quadrotor->payload from the vertical) and tilt (body z from the vertical) [rad]."""
    dx = px - s[0]
    dy = py - s[1]
    dz = pz - s[2]
    sw = math.atan2(math.sqrt(dx * dx + dy * dy), dz)
    tl = math.acos(min(1.0, max(-1.0, s[iR + 8])))
    return sw, tl


@njit(cache=True)
def clearance(obs, t, s, veh, clear, broad):
    """Running minimum clearance [m]: quadrotor sphere, payload sphere and every cable segment.

    Obstacles whose bounding-circle bound cannot lower ``clear`` nor reach the cable (farther
    than ``broad`` from the quadrotor) are skipped; segments are searched only where the
    1-Lipschitz bound from their end points allows a new minimum.
    """
    n = veh.n
    body_r = veh.body_radius
    pay_r = veh.payload_radius
    lengths = veh.link_lengths
    for j in range(obs.shape[0]):
        lb = lower_bound(obs, j, t, s[0], s[1])
        if lb - body_r >= clear and lb >= broad:
            continue
        dq, _, _, _ = signed_distance(obs, j, t, s[0], s[1], s[2])
        if dq - body_r < clear:
            clear = dq - body_r
        if dq < broad:
            ax_, ay_, az_, da = s[0], s[1], s[2], dq
            for i in range(n):
                li = lengths[i]
                bx_ = ax_ + li * s[6 + 3 * i]
                by_ = ay_ + li * s[7 + 3 * i]
                bz_ = az_ + li * s[8 + 3 * i]
                db, _, _, _ = signed_distance(obs, j, t, bx_, by_, bz_)
                if i == n - 1 and db - pay_r < clear:
                    clear = db - pay_r
                if min(da, db) - 0.5 * li < clear:
                    dseg = segment_distance(obs, j, t, ax_, ay_, az_, bx_, by_, bz_)
                    if dseg < clear:
                        clear = dseg
                ax_, ay_, az_, da = bx_, by_, bz_, db
    return clear


@njit(cache=True)
def advance_leader(lead, F, gains, obs, t, target, lp, dt):
    """IAPF force at the leader (eqs 14-18), then one leader step (eq 19 with damping and limits).

    Returns the leader state at the start of the step and its effective acceleration (the
    controller's reference and feed-forward).
    """
    Fx, Fy, Fz = iapf_force(lead[0], lead[1], lead[2], target[0], target[1], target[2], gains, obs, t, lp)
    lx, ly, lz, lvx, lvy, lvz = lead[0], lead[1], lead[2], lead[3], lead[4], lead[5]
    F[0] = Fx
    F[1] = Fy
    F[2] = Fz
    lax, lay, laz = leader_step(lead, F, lp, dt)
    return lx, ly, lz, lvx, lvy, lvz, lax, lay, laz


@njit(cache=True)
def record_step(r, t, s, lx, ly, lz, lvx, lvy, lvz, f, tx, ty, tz, phi_d, theta_d, clear):
    """Write one recorded row (record_dtype)."""
    r.t = t
    st = r.state
    for j in range(s.shape[0]):
        st[j] = s[j]
    ld = r.leader
    ld[0] = lx
    ld[1] = ly
    ld[2] = lz
    ld[3] = lvx
    ld[4] = lvy
    ld[5] = lvz
    r.thrust = f
    tq = r.torque
    tq[0] = tx
    tq[1] = ty
    tq[2] = tz
    ad = r.attitude_des
    ad[0] = phi_d
    ad[1] = theta_d
    r.clearance = clear


@njit(cache=True)
def diverged(s, sim, iR, cos_tilt):
    """Non-finite state, |x| beyond the position limit, or tilt beyond the tilt limit."""
    for j in range(s.shape[0]):
        if not math.isfinite(s[j]):
            return True
    lim = sim.position_limit
    return abs(s[0]) > lim or abs(s[1]) > lim or abs(s[2]) > lim or s[iR + 8] < cos_tilt


@njit(cache=True)
def stuck_timer(lead, target, lp, slow, dt):
    """Time [s] the leader has been slower than stuck_speed while farther than stuck_radius from the target."""
    lsp = math.sqrt(lead[3] ** 2 + lead[4] ** 2 + lead[5] ** 2)
    ld = math.sqrt((lead[0] - target[0]) ** 2 + (lead[1] - target[1]) ** 2 + (lead[2] - target[2]) ** 2)
    if lsp < lp.stuck_speed and ld > lp.stuck_radius:
        return slow + dt
    return 0.0


@njit(cache=True)
def trapezoid(J, dt, t, prev_e, e):
    """Eq (24) by the trapezoidal rule: J + int_{t-dt}^{t} t' |e| dt'."""
    return J + 0.5 * dt * ((t - dt) * prev_e + t * e)


# --------------------------------------------------------------------------- one flight


@njit(cache=True)
def fly(gains, p, obs, start, target, dist, rec, out):
    """One closed-loop flight of ``gains`` [k_mx, k_my, k_mz, k_tx, k_ty, k_tz] with parameters ``p``
    (records.params_dtype); fills the record ``out`` (FLIGHT_DTYPE) and the first rows of ``rec``
    (record_dtype; may be empty)."""
    veh, sim, lp = p.vehicle, p.sim, p.leader
    n = veh.n
    iR = 6 + 6 * n
    dt = sim.dt
    T = sim.horizon
    steps = int(round(T / dt))
    s = initial_state(start, veh)
    lead = np.zeros(6)
    lead[0] = start[0]
    lead[1] = start[1]
    lead[2] = start[2]
    F = np.zeros(3)
    integ = np.zeros(3)
    ws = plant_work(n)
    e0 = math.sqrt((target[0] - start[0]) ** 2 + (target[1] - start[1]) ** 2 + (target[2] - start[2]) ** 2)
    margin = sim.collision_margin
    cos_tilt = math.cos(sim.tilt_limit)
    broad = veh.cable_length + veh.body_radius + margin + 0.5  # farther obstacles cannot touch the cable
    J = 0.0
    status = REACHED  # until a failure, or the horizon without settling (TIMEOUT, set at the end)
    clear = sim.clearance_cap
    last_out = 0.0
    swing = 0.0
    tilt_max = 0.0
    path = 0.0
    hold = 0.0
    slow = 0.0
    nrec = 0
    prev_e = e0
    prev_px, prev_py, prev_pz = start[0], start[1], start[2]
    t = 0.0
    ndist = dist.shape[0]
    for k in range(steps + 1):
        t = k * dt
        # ---- fitness (eqs 24-25) and flight metrics on the current state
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
        sw, tl = swing_and_tilt(s, px, py, pz, iR)
        swing = sw if sw > swing else swing
        tilt_max = tl if tl > tilt_max else tilt_max
        clear = clearance(obs, t, s, veh, clear, broad)
        if clear < margin:
            status = COLLISION
        if status != REACHED or k == steps:
            break
        # ---- leader, control, recording
        lx, ly, lz, lvx, lvy, lvz, lax, lay, laz = advance_leader(lead, F, gains, obs, t, target, lp, dt)
        di = k if k < ndist else ndist - 1
        f, tx, ty, tz, phi_d, theta_d = control_step(s, lx, ly, lz, lvx, lvy, lvz, lax, lay, laz, p.position,
                                                     p.attitude, veh, integ, dt)
        tx += dist[di, 3]
        ty += dist[di, 4]
        tz += dist[di, 5]
        if rec.shape[0] > 0 and k % sim.record_every == 0 and nrec < rec.shape[0]:
            record_step(rec[nrec], t, s, lx, ly, lz, lvx, lvy, lvz, f, tx, ty, tz, phi_d, theta_d, clear)
            nrec += 1
        # ---- plant
        rk4_step(s, f, tx, ty, tz, dist[di, 0], dist[di, 1], dist[di, 2], veh, dt, ws)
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
    if status != REACHED:
        # failure: the error is frozen for the rest of the horizon, plus the do-nothing cost
        J += prev_e * (T * T - t * t) / 2.0 + sim.penalty_scale * e0 * T * T / 2.0
    elif prev_e > sim.settle_radius:
        status = TIMEOUT  # no failure, no penalty, but not at the target when the flight ended
    out.J = J
    out.status = status
    out.t_end = t
    out.min_clearance = clear
    out.settling_time = last_out if status == REACHED else np.nan
    out.max_swing = swing
    out.final_error = prev_e
    out.max_tilt = tilt_max
    out.n_rec = nrec
    out.path_length = path


@njit(cache=True, parallel=True)
def fly_batch(gains, params, obs, start, target, dist, slot, rec, out):
    """Every row of ``gains`` (N, 6) in parallel; particle i records into ``rec[slot[i]]`` if slot[i] >= 0.

    ``params``: (1,) array of records.params_dtype (records.kernel_params).
    """
    for i in prange(gains.shape[0]):
        if slot[i] >= 0:
            fly(gains[i], params[0], obs, start, target, dist, rec[slot[i]], out[i])
        else:
            fly(gains[i], params[0], obs, start, target, dist, rec[0, :0], out[i])
