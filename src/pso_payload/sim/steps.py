"""The named steps of a closed-loop flight (numba), each with its equations (paper §III-§IV).

kernel.fly calls them in order every step of dt: fitness (``trapezoid``, eqs 24-25) and flight
metrics (``payload_position``, ``swing_and_tilt``, ``clearance``, ``below_ground``) on the current
state -> ``advance_leader`` (IAPF eqs 14-18, leader eq 19) -> ``control.control_step`` (eqs
27-31, 44-46) -> ``plant.rk4_step`` (eqs 1-3) -> termination (``diverged``, ``stuck_timer``,
``payload_speed`` for the early stop).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .cost import DELIVERY, SAFE
from .obstacles import cull_key, lower_bound, segment_distance, signed_distance
from .leader import iapf_force_culled, leader_step
from .planner import field, reference, step_with
from .statuses import PRUNED, REACHED, STUCK, TIMEOUT
from .tuned import cbf_gamma, cbf_margin

BARRIER_FLOOR = 1e-6  # smallest (clearance - margin) / band the barrier uses


@njit(cache=True, error_model="numpy", _nrt=False)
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


@njit(cache=True, error_model="numpy", _nrt=False)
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


SWING_MARGIN = 1e-9  # relative margin of :func:`below_peak`'s test, far above atan2's and the products' rounding


@njit(cache=True, error_model="numpy", _nrt=False)
def swing_legs(s, px, py, pz):
    """The swing's legs: horizontal and downward distance from the quadrotor to the payload [m]; the swing
    angle from the vertical is atan2(horizontal, down) [rad]."""
    dx = px - s[0]
    dy = py - s[1]
    return math.sqrt(dx * dx + dy * dy), pz - s[2]


@njit(cache=True, error_model="numpy")
def below_peak(h, v, hp, vp):
    """True only if atan2(h, v) is certainly below atan2(hp, vp), the running peak, without computing it: both
    below the horizontal (v, vp > 0) and h vp < hp v (1 - SWING_MARGIN), i.e. tan(swing) below tan(peak) by
    far more than the rounding of the products and of atan2 (at most an ulp or two), so the computed atan2 could
    not exceed the peak either; the flight then needs no atan2 (the peak is unchanged, the limit not crossed)."""
    return v > 0.0 and vp > 0.0 and h * vp < hp * v * (1.0 - SWING_MARGIN)


@njit(cache=True, error_model="numpy", inline="always")
def swing_step(s, px, py, pz, k, swing, peak_h, peak_v, every):
    """Step k's swing angle [rad] and the legs (peak_h, peak_v) of the running peak ``swing``: atan2 of
    :func:`swing_legs`, skipped (the peak itself returned, which changes no maximum and crosses no limit) where
    :func:`below_peak` proves no new peak, unless ``every`` (cost=safe's swing barrier needs every angle)."""
    sh, sv = swing_legs(s, px, py, pz)
    if not every and k > 0 and below_peak(sh, sv, peak_h, peak_v):
        return swing, peak_h, peak_v
    sw = math.atan2(sh, sv)
    if sw > swing:
        return sw, sh, sv
    return sw, peak_h, peak_v


@njit(cache=True, error_model="numpy", _nrt=False)
def tilt_cosine(s, iR):
    """The cosine of the tilt (body z from the vertical), clipped to [-1, 1]: the flight keeps the smallest and
    takes its acos once at the end (acos is decreasing, so that is the largest tilt, bitwise the largest acos)."""
    return min(1.0, max(-1.0, s[iR + 8]))


@njit(cache=True, error_model="numpy")
def clearance(obs, t, s, veh, cutoff, broad):
    """Clearance [m] of the vehicle now, up to ``cutoff``: min(cutoff, quadrotor sphere, payload sphere,
    every cable segment) over the obstacles.

    Obstacles whose bounding-circle bound cannot come below the (shrinking) cutoff nor reach the
    cable (farther than ``broad`` from the quadrotor) are skipped; segments are searched only where
    the 1-Lipschitz bound from their end points allows a new minimum. With ``cutoff`` = the running
    minimum this returns the new running minimum.
    """
    n = veh.n
    body_r = veh.body_radius
    pay_r = veh.payload_radius
    lengths = veh.link_lengths
    clear = cutoff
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


@njit(cache=True, error_model="numpy", _nrt=False)
def clearance_culled(obs, t, s, veh, cutoff, broad, key, spd, travel):
    """:func:`clearance` (the same value, bitwise) with the obstacle cull: obstacle j is skipped without
    computing its lower bound while its bound ``key[j] - spd[j] t - travel`` (cull_key) passes the skip test
    of :func:`clearance`; else its lower bound is computed as there and its key refreshed."""
    n = veh.n
    body_r = veh.body_radius
    pay_r = veh.payload_radius
    lengths = veh.link_lengths
    clear = cutoff
    for j in range(obs.shape[0]):
        bnd = key[j] - spd[j] * t - travel
        if bnd - body_r >= clear and bnd >= broad:
            continue
        lb = lower_bound(obs, j, t, s[0], s[1])
        key[j] = cull_key(obs, j, t, s[0], s[1], lb, spd[j], travel)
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


@njit(cache=True, error_model="numpy")
def barrier(d, margin, band):
    """Clearance barrier [-]: with u = (d - margin) / band, b = (1 - u)^2 / u for 0 < u < 1, 0 for u >= 1.

    b falls from +inf at the margin to 0 at margin + band, smoothly (b and b' vanish at u = 1), so
    a flight that grazes the margin costs more the closer it gets: the optimum cannot sit on the
    collision cliff. u is floored at BARRIER_FLOOR (b <= 1e6).
    """
    if d >= margin + band:
        return 0.0
    u = (d - margin) / band
    u = u if u > BARRIER_FLOOR else BARRIER_FLOOR
    return (1.0 - u) * (1.0 - u) / u


@njit(cache=True, error_model="numpy", _nrt=False)
def below_ground(s, veh, tolerance):
    """True if the quadrotor sphere or a link mass is deeper than ``tolerance`` below the ground z = 0
    (z down; the cable between two points above the ground is above it)."""
    if s[2] + veh.body_radius > tolerance:
        return True
    z = s[2]
    lengths = veh.link_lengths
    for i in range(veh.n):
        z += lengths[i] * s[8 + 3 * i]
        if z > tolerance:
            return True
    return False


@njit(cache=True, error_model="numpy", _nrt=False)
def advance_leader(lead, F, gains, obs, t, target, lp, dt, s, veh, k, work, hist, init, ref, key, spd, travel, key_c,
                   travel_c, reach_c):
    """IAPF force (eqs 14-18), then one leader step (eq 19 with damping and limits); the planner options
    of issue 20 (planner.py) where they are on.

    The field is evaluated at the leader (``lp.feedback`` = 0) or at the payload position estimated
    from the vehicle, r_q + L e3 (1, the paper's r_l with the sign for e3 down). Returns the leader
    state at the start of the step and its effective acceleration (the controller's reference and
    feed-forward; ZV-shaped with ``lp.shaper`` = zv: ``hist`` the shaper's history, ``init`` the
    reference at rest, ``ref`` (9,) scratch). ``work``: the CBF filter's constraint rows. ``key``, ``spd``,
    ``travel``: the obstacle cull of the field's point (leader.iapf_force_culled, whole_body.whole_body_force_culled,
    obstacles.cull_key); ``key_c``, ``travel_c``: that of the leader point for the CBF filter, ``reach_c`` its
    cbf.cbf_reach (planner.step_with).
    ``gains`` (6 + m,): the six gains, then the tuned planner parameters (tuned.py).
    """
    if lp.feedback == 1:
        qx, qy, qz = s[0], s[1], s[2] + veh.cable_length
    else:
        qx, qy, qz = lead[0], lead[1], lead[2]
    Fx, Fy, Fz = field(qx, qy, qz, target, gains, obs, t, lp, s, veh, key, spd, travel)
    lx, ly, lz, lvx, lvy, lvz = lead[0], lead[1], lead[2], lead[3], lead[4], lead[5]
    F[0] = Fx
    F[1] = Fy
    F[2] = Fz
    lax, lay, laz = step_with(lead, F, lp, dt, obs, t, veh, work, cbf_gamma(gains, lp), cbf_margin(gains, lp), key_c,
                              spd, travel_c, reach_c)
    if lp.shaper == 0:
        return lx, ly, lz, lvx, lvy, lvz, lax, lay, laz
    ref[0], ref[1], ref[2], ref[3], ref[4], ref[5], ref[6], ref[7], ref[8] = lx, ly, lz, lvx, lvy, lvz, lax, lay, laz
    reference(ref, hist, init, k, lp, veh, dt)
    return ref[0], ref[1], ref[2], ref[3], ref[4], ref[5], ref[6], ref[7], ref[8]


@njit(cache=True, error_model="numpy", _nrt=False)
def advance_leader_paper(lead, F, gains, obs, t, target, lp, dt, s, cable_length, key, spd, travel):
    """:func:`advance_leader` with every planner option off (the paper's leader; the same values, bitwise):
    the culled IAPF field (leader.iapf_force_culled) and leader.leader_step, without the options' branches and
    work arrays, so that the default flight loop stays as small as before issue 20."""
    if lp.feedback == 1:
        qx, qy, qz = s[0], s[1], s[2] + cable_length
    else:
        qx, qy, qz = lead[0], lead[1], lead[2]
    Fx, Fy, Fz = iapf_force_culled(qx, qy, qz, target[0], target[1], target[2], gains, obs, t, lp, key, spd, travel)
    lx, ly, lz, lvx, lvy, lvz = lead[0], lead[1], lead[2], lead[3], lead[4], lead[5]
    F[0] = Fx
    F[1] = Fy
    F[2] = Fz
    lax, lay, laz = leader_step(lead, F, lp, dt)
    return lx, ly, lz, lvx, lvy, lvz, lax, lay, laz


@njit(cache=True, error_model="numpy", _nrt=False)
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


@njit(cache=True, error_model="numpy", _nrt=False)
def diverged(s, sim, iR, cos_tilt):
    """Non-finite state, |x| beyond the position limit, or tilt beyond the tilt limit."""
    for j in range(s.shape[0]):
        if not math.isfinite(s[j]):
            return True
    lim = sim.position_limit
    return abs(s[0]) > lim or abs(s[1]) > lim or abs(s[2]) > lim or s[iR + 8] < cos_tilt


@njit(cache=True, error_model="numpy", _nrt=False)
def stuck_timer(lead, target, lp, slow, dt):
    """Time [s] the leader has been slower than stuck_speed while farther than stuck_radius from the target."""
    lsp = math.sqrt(lead[3] ** 2 + lead[4] ** 2 + lead[5] ** 2)
    ld = math.sqrt((lead[0] - target[0]) ** 2 + (lead[1] - target[1]) ** 2 + (lead[2] - target[2]) ** 2)
    if lsp < lp.stuck_speed and ld > lp.stuck_radius:
        return slow + dt
    return 0.0


@njit(cache=True, error_model="numpy")
def trapezoid(J, dt, t, prev_e, e):
    """Eq (24) by the trapezoidal rule: J + int_{t-dt}^{t} t' |e| dt'."""
    return J + 0.5 * dt * ((t - dt) * prev_e + t * e)




@njit(cache=True, error_model="numpy")
def flight_consts(p):
    """A flight's constants from the parameters ``p``: (safe, swing_int, peak, reach, broad, paper_leader) = the
    clearance barrier on (safe, delivery), the swing barrier integrated (safe) or on the peak swing (delivery),
    the barrier's reach [m], the broad-phase radius [m] beyond which an obstacle cannot touch the vehicle or come
    within that reach, and whether every planner option is off (the paper's leader)."""
    veh, sim, lp, cost = p.vehicle, p.sim, p.leader, p.cost
    margin = sim.collision_margin
    safe = cost.kind >= SAFE
    swing_int = cost.kind == SAFE and sim.swing_limit < np.inf
    peak = cost.kind == DELIVERY and sim.swing_limit < np.inf
    reach = margin + cost.band if safe else -np.inf
    broad = veh.cable_length + veh.body_radius + margin + 0.5
    if safe:
        broad = max(broad, veh.cable_length + reach)
    paper_leader = not lp.whole_body and not lp.cbf and lp.shaper == 0
    return safe, swing_int, peak, reach, broad, paper_leader


@njit(cache=True, error_model="numpy")
def planner_rows(K, p):
    """Rows of the planner options' work arrays for K obstacles: (CBF constraint rows, ZV shaper history rows)."""
    veh, lp = p.vehicle, p.leader
    cbf = K * (1 + 2 * veh.n) if lp.cbf else 0
    shaper = int(math.floor(math.pi / (veh.swing_omega * p.sim.dt))) + 2 if lp.shaper == 1 else 0
    return cbf, shaper


@njit(cache=True, error_model="numpy")
def final_cost(J, status, prev_e, e0, t, T, sim, cost):
    """The flight's J and status at its end (t [s] of horizon T): a failure adds its error frozen for the rest of T
    plus the do-nothing cost (eq 25's penalty); a flight not at the target when T ended is a timeout, a failure
    with the remaining error under the delivery cost, which also charges an early failure that timeout penalty of
    its held error, and a safety failure safety_penalty do-nothing costs more (cost.py); a pruned J stays the lower
    bound it is."""
    if status == PRUNED:
        pass
    elif status != REACHED:
        J += prev_e * (T * T - t * t) / 2.0 + sim.penalty_scale * e0 * T * T / 2.0
        if cost.kind == DELIVERY:
            J += sim.penalty_scale * prev_e * T * T / 2.0  # as a timeout with the held error (cost.py)
            if status != STUCK:  # collision, swing, diverged: unsafe
                J += cost.safety_penalty * sim.penalty_scale * e0 * T * T / 2.0
    elif prev_e > sim.settle_radius:
        status = TIMEOUT
        if cost.kind == DELIVERY:
            J += sim.penalty_scale * (e0 + prev_e) * T * T / 2.0
    return J, status
