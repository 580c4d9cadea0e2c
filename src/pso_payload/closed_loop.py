"""The whole hierarchy for a batch of IAPF gain vectors (paper §III-§IV), in one numba kernel.

Per step (dt, zero-order hold): IAPF force at the leader -> leader step -> sliding-mode force
-> thrust and desired roll/pitch -> PID torques -> RK4 plant step; obstacles, collisions and the
fitness J = int t |e| dt (eqs 24-25, payload position error) are evaluated on the way.
Particles are independent (``prange``): a collision or divergence ends that particle only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange
from scipy.signal import lfilter

from . import plant as _plant
from .attitude_control import AttitudeControlParams, euler_rates, euler_zyx, pid_torque
from .layouts import Scenario
from .leader import LeaderParams, iapf_force, leader_step
from .obstacles import Obstacles, lower_bound, segment_distance, signed_distance
from .plant import VehicleParams, rk4_step, state_size
from .position_control import PositionControlParams, smc_force, thrust_and_attitude

STATUS = ("ok", "collision", "diverged", "stuck")
OK, COLLISION, DIVERGED, STUCK = range(4)
DISTURBANCES = ("none", "constant", "gusts")
GAIN_NAMES = ("k_mx", "k_my", "k_mz", "k_tx", "k_ty", "k_tz")
GAIN_BOUNDS = (0.001, 1.0)
# RK4 is stable for |lambda dt| < 2.78; the stiffest closed-loop pole of the default presets is
# ~60 rad/s, the cable's highest mode ~27 rad/s: dt above this bound is refused.
DT_MAX = 0.02


@dataclass(frozen=True)
class ControlParams:
    """Position (§III.B) and attitude (§III.C) control presets."""

    position: PositionControlParams = field(default_factory=PositionControlParams)
    attitude: AttitudeControlParams = field(default_factory=AttitudeControlParams)


def paper_printed_control() -> ControlParams:
    """The gains printed in §IV, read as SI (k_p, k_d, k_i as torque gains; Lambda, M as SMC)."""
    return ControlParams(
        position=PositionControlParams(lam=(0.04, 0.04, 0.8), k_switch=(0.06, 0.06, 0.08), phi=(0.01, 0.01, 0.01)),
        attitude=AttitudeControlParams(kp=(0.05, 0.05, 0.08), kd=(0.6, 0.6, 0.8), ki=(0.15, 0.15, 0.1), scaling="torque"),
    )


@dataclass(frozen=True)
class SimConfig:
    """Integration, horizon, termination and penalty settings (SI units)."""

    dt: float = 0.01  # step [s]: J within 0.3 % of dt = 1 ms on the paper layout (docs/model.md)
    horizon: float = 80.0  # [s]
    early_stop: bool = True  # stop a particle once settled (J completed analytically)
    stop_radius: float = 0.05  # settled for early stop: |e| below this [m] ...
    stop_speed: float = 0.05  # ... payload speed below this [m/s] ...
    stop_hold: float = 2.0  # ... for this long [s]
    settle_radius: float = 0.25  # settling time: last time |e| > this [m]
    tilt_limit: float = 1.2  # diverged beyond this tilt [rad]
    position_limit: float = 1e4  # diverged beyond this |x| [m]
    clearance_cap: float = 10.0  # min clearance is reported up to this value [m]
    penalty_scale: float = 1.0  # failure penalty in units of the do-nothing cost |e0| T^2 / 2
    disturbance: str = "none"  # none | constant | gusts
    force_dis: tuple[float, float, float] = (0.0, 0.0, 0.0)  # constant / mean F_dis [N]
    torque_dis: tuple[float, float, float] = (0.0, 0.0, 0.0)  # constant / mean tau_dis [N m]
    gust_std: float = 0.5  # std of the gust force (Ornstein-Uhlenbeck) [N]
    gust_tau: float = 2.0  # gust correlation time [s]
    disturbance_seed: int = 0  # the same gusts for every particle (common random numbers)
    record_every: int = 4  # recorded trajectories keep every k-th step
    collision_margin: float = 0.0  # a clearance below this counts as a collision [m] (paper: 0)

    def __post_init__(self) -> None:
        if not isinstance(self.dt, (int, float)) or not (0 < self.dt <= DT_MAX):
            raise ValueError(f"sim.dt must be in (0, {DT_MAX}] s (RK4 stability and accuracy), got {self.dt!r}")
        if not (self.horizon > self.dt) or not math.isfinite(self.horizon):
            raise ValueError(f"sim.horizon must be finite and > sim.dt, got {self.horizon!r}")
        if self.disturbance not in DISTURBANCES:
            raise ValueError(f"sim.disturbance must be one of {DISTURBANCES}, got {self.disturbance!r}")
        for name in ("stop_radius", "stop_speed", "stop_hold", "settle_radius", "tilt_limit", "position_limit",
                     "clearance_cap", "gust_tau"):
            v = getattr(self, name)
            if not (v > 0) or not math.isfinite(v):
                raise ValueError(f"sim.{name} must be a finite number > 0, got {v!r}")
        if not (0 <= self.collision_margin < self.clearance_cap):
            raise ValueError(f"sim.collision_margin must be in [0, sim.clearance_cap) m, got {self.collision_margin!r}")
        if not (self.penalty_scale >= 0) or not (self.gust_std >= 0):
            raise ValueError("sim.penalty_scale and sim.gust_std must be >= 0")
        for name in ("force_dis", "torque_dis"):
            v = tuple(getattr(self, name))
            if len(v) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
                raise ValueError(f"sim.{name} must be 3 finite numbers (x, y, z) [N or N m], got {v!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if not isinstance(self.record_every, int) or self.record_every < 1:
            raise ValueError(f"sim.record_every must be an integer >= 1, got {self.record_every!r}")

    @property
    def steps(self) -> int:
        return int(round(self.horizon / self.dt))

    def packed(self) -> np.ndarray:
        return np.array([self.dt, self.horizon, float(self.early_stop), self.stop_radius, self.stop_speed,
                         self.stop_hold, self.settle_radius, self.tilt_limit, self.position_limit,
                         self.clearance_cap, self.penalty_scale, float(self.record_every),
                         self.collision_margin], dtype=np.float64)


def disturbance_series(sim: SimConfig) -> np.ndarray:
    """(S, 6) rows [F_dis, tau_dis] per step; S = 1 for none/constant. Seeded OU gusts."""
    base = np.array([*sim.force_dis, *sim.torque_dis], dtype=np.float64)
    if sim.disturbance == "none":
        return np.zeros((1, 6))
    if sim.disturbance == "constant":
        return base[None, :]
    rng = np.random.default_rng(sim.disturbance_seed)
    a = math.exp(-sim.dt / sim.gust_tau)
    noise = rng.standard_normal((sim.steps, 3)) * sim.gust_std * math.sqrt(1 - a * a)
    noise[0] = 0.0  # calm at t = 0
    g = lfilter([1.0], [1.0, -a], noise, axis=0)  # g[k] = a g[k-1] + noise[k]
    out = np.tile(base, (sim.steps, 1))
    out[:, :3] += g
    return out


# result columns of the per-particle output row
_J, _STATUS, _TEND, _CLEAR, _SETTLE, _SWING, _FERR, _TILT, _NREC, _PATH = range(10)
_NOUT = 10


@njit(cache=True)
def _payload(s, vp, n):
    x = s[0]
    y = s[1]
    z = s[2]
    for i in range(n):
        li = vp[6 + n + i]
        x += li * s[6 + 3 * i]
        y += li * s[7 + 3 * i]
        z += li * s[8 + 3 * i]
    return x, y, z


@njit(cache=True)
def control_step(s, lx, ly, lz, lvx, lvy, lvz, lax, lay, laz, cp, ap, vp, integ, dt, MT, L, g, f_max):
    """Sliding-mode position control then PID attitude control for one sample.

    The quadrotor reference is the leader (a virtual payload point) raised by the cable length:
    r_p = r_leader - L e3. Returns (f [N], tau_x, tau_y, tau_z [N m], phi_d, theta_d [rad]);
    updates the attitude integrators ``integ`` in place.
    """
    n = int(vp[5])
    iR = 6 + 6 * n
    iO = 15 + 6 * n
    phi, theta, psi = euler_zyx(s, iR)
    ux, uy, uz = smc_force(lx - s[0], ly - s[1], lz - L - s[2], lvx - s[3], lvy - s[4], lvz - s[5],
                           lax, lay, laz, cp, MT, g)
    f, phi_d, theta_d = thrust_and_attitude(ux, uy, uz, psi, cp[9], f_max, s[iR + 2], s[iR + 5], s[iR + 8])
    dphi, dth, dpsi = euler_rates(phi, theta, s[iO], s[iO + 1], s[iO + 2])
    tx, ty, tz = pid_torque(phi, theta, psi, phi_d, theta_d, 0.0, dphi, dth, dpsi, integ, ap, vp, dt)
    return f, tx, ty, tz, phi_d, theta_d


@njit(cache=True)
def _fly(gains, vp, cp, ap, lp, sp, obs, start, target, dist, rec, out):
    """One closed-loop flight; fills ``out`` (see the _J.. columns) and ``rec`` if it has rows."""
    n = int(vp[5])
    m = 18 + 6 * n
    dt = sp[0]
    T = sp[1]
    steps = int(round(T / dt))
    early = sp[2] > 0.5
    rec_every = int(sp[11])
    MT = vp[0]
    L = 0.0
    for i in range(n):
        MT += vp[6 + i]
        L += vp[6 + n + i]
    g = vp[4]
    f_max = vp[6 + 2 * n] * MT * g
    body_r = vp[7 + 2 * n]
    pay_r = vp[8 + 2 * n]
    s = np.zeros(m)
    s[0] = start[0]
    s[1] = start[1]
    s[2] = start[2] - L
    for i in range(n):
        s[8 + 3 * i] = 1.0
    iR = 6 + 6 * n
    s[iR] = 1.0
    s[iR + 4] = 1.0
    s[iR + 8] = 1.0
    lead = np.zeros(6)
    lead[0] = start[0]
    lead[1] = start[1]
    lead[2] = start[2]
    F = np.zeros(3)
    integ = np.zeros(3)
    k1 = np.zeros(m)
    k2 = np.zeros(m)
    k3 = np.zeros(m)
    k4 = np.zeros(m)
    tmp = np.zeros(m)
    tens = np.zeros(3 * n)
    work = np.zeros(3 * n)
    e0 = math.sqrt((target[0] - start[0]) ** 2 + (target[1] - start[1]) ** 2 + (target[2] - start[2]) ** 2)
    cap = sp[9]
    margin = sp[12]
    cos_tilt = math.cos(sp[7])
    broad = L + body_r + margin + 0.5  # obstacles farther than this from the quadrotor cannot touch the cable
    J = 0.0
    status = 0
    clear = cap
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
    k = 0
    ndist = dist.shape[0]
    for k in range(steps + 1):
        t = k * dt
        px, py, pz = _payload(s, vp, n)
        ex = target[0] - px
        ey = target[1] - py
        ez = target[2] - pz
        e = math.sqrt(ex * ex + ey * ey + ez * ez)
        if k > 0:
            J += 0.5 * dt * ((t - dt) * prev_e + t * e)  # trapezoidal rule, eq (24)
            path += math.sqrt((px - prev_px) ** 2 + (py - prev_py) ** 2 + (pz - prev_pz) ** 2)
        prev_e = e
        prev_px, prev_py, prev_pz = px, py, pz
        if e > sp[6]:
            last_out = t
        # swing: angle of quadrotor->payload from the vertical
        dx = px - s[0]
        dy = py - s[1]
        dz = pz - s[2]
        sw = math.atan2(math.sqrt(dx * dx + dy * dy), dz)
        swing = sw if sw > swing else swing
        tl = math.acos(min(1.0, max(-1.0, s[iR + 8])))
        tilt_max = tl if tl > tilt_max else tilt_max
        # ---- collisions and clearance
        for j in range(obs.shape[0]):
            lb = lower_bound(obs, j, t, s[0], s[1])
            if lb - body_r >= clear and lb >= broad:
                continue  # cannot lower the clearance nor touch the cable
            dq, _, _, _ = signed_distance(obs, j, t, s[0], s[1], s[2])
            if dq - body_r < clear:
                clear = dq - body_r
            if dq < broad:
                # link masses, then segments only where the 1-Lipschitz bound allows a new minimum
                ax_, ay_, az_, da = s[0], s[1], s[2], dq
                for i in range(n):
                    li = vp[6 + n + i]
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
        if clear < margin:
            status = 1
        if status != 0 or k == steps:
            break
        # ---- leader (eq 19 with the configured damping and limits)
        Fx, Fy, Fz = iapf_force(lead[0], lead[1], lead[2], target[0], target[1], target[2], gains, obs, t, lp)
        lx, ly, lz, lvx, lvy, lvz = lead[0], lead[1], lead[2], lead[3], lead[4], lead[5]
        F[0] = Fx
        F[1] = Fy
        F[2] = Fz
        lax, lay, laz = leader_step(lead, F, lp, dt)
        di = k if k < ndist else ndist - 1
        f, tx, ty, tz, phi_d, theta_d = control_step(s, lx, ly, lz, lvx, lvy, lvz, lax, lay, laz, cp, ap, vp,
                                                     integ, dt, MT, L, g, f_max)
        tx += dist[di, 3]
        ty += dist[di, 4]
        tz += dist[di, 5]
        if rec.shape[0] > 0 and k % rec_every == 0 and nrec < rec.shape[0]:
            r = rec[nrec]
            r[0] = t
            for j in range(m):
                r[1 + j] = s[j]
            for j in range(6):
                r[1 + m + j] = (lx, ly, lz, lvx, lvy, lvz)[j]
            r[7 + m] = f
            r[8 + m] = tx
            r[9 + m] = ty
            r[10 + m] = tz
            r[11 + m] = phi_d
            r[12 + m] = theta_d
            r[13 + m] = clear
            nrec += 1
        # ---- plant
        rk4_step(s, f, tx, ty, tz, dist[di, 0], dist[di, 1], dist[di, 2], vp, dt, k1, k2, k3, k4, tmp, tens, work)
        # ---- divergence / stuck / settled
        bad = False
        for j in range(m):
            if not math.isfinite(s[j]):
                bad = True
                break
        if bad or abs(s[0]) > sp[8] or abs(s[1]) > sp[8] or abs(s[2]) > sp[8] or s[iR + 8] < cos_tilt:
            status = 2
            t = t + dt
            break
        lsp = math.sqrt(lead[3] ** 2 + lead[4] ** 2 + lead[5] ** 2)
        ld = math.sqrt((lead[0] - target[0]) ** 2 + (lead[1] - target[1]) ** 2 + (lead[2] - target[2]) ** 2)
        if lsp < lp[6] and ld > lp[8]:
            slow += dt
            if slow >= lp[7]:
                status = 3
                t = t + dt
                break
        else:
            slow = 0.0
        if early and e < sp[3]:
            # payload speed from the plant velocities: v + sum l_i omega_i x q_i
            vx_ = s[3]
            vy_ = s[4]
            vz_ = s[5]
            for i in range(n):
                li = vp[6 + n + i]
                wx, wy, wz = s[6 + 3 * n + 3 * i], s[7 + 3 * n + 3 * i], s[8 + 3 * n + 3 * i]
                qx, qy, qz = s[6 + 3 * i], s[7 + 3 * i], s[8 + 3 * i]
                vx_ += li * (wy * qz - wz * qy)
                vy_ += li * (wz * qx - wx * qz)
                vz_ += li * (wx * qy - wy * qx)
            pv = math.sqrt(vx_ * vx_ + vy_ * vy_ + vz_ * vz_)
            if pv < sp[4]:
                hold += dt
                if hold >= sp[5]:
                    t = t + dt
                    px, py, pz = _payload(s, vp, n)
                    e = math.sqrt((target[0] - px) ** 2 + (target[1] - py) ** 2 + (target[2] - pz) ** 2)
                    J += 0.5 * dt * ((t - dt) * prev_e + t * e)
                    J += e * (T * T - t * t) / 2.0  # the error is taken to stay for the rest of T
                    prev_e = e
                    break
            else:
                hold = 0.0
        else:
            hold = 0.0
    if status != 0:
        # failure: the error is frozen for the rest of the horizon, plus the do-nothing cost
        J += prev_e * (T * T - t * t) / 2.0 + sp[10] * e0 * T * T / 2.0
    out[_J] = J
    out[_STATUS] = status
    out[_TEND] = t
    out[_CLEAR] = clear
    out[_SETTLE] = last_out if (status == 0 and prev_e <= sp[6]) else np.nan
    out[_SWING] = swing
    out[_FERR] = prev_e
    out[_TILT] = tilt_max
    out[_NREC] = nrec
    out[_PATH] = path


@njit(cache=True, parallel=True)
def _fly_batch(gains, vp, cp, ap, lp, sp, obs, start, target, dist, slot, rec, out):
    for i in prange(gains.shape[0]):
        if slot[i] >= 0:
            _fly(gains[i], vp, cp, ap, lp, sp, obs, start, target, dist, rec[slot[i]], out[i])
        else:
            _fly(gains[i], vp, cp, ap, lp, sp, obs, start, target, dist, rec[0, :0], out[i])


# --------------------------------------------------------------------------- python API


@dataclass
class Trajectory:
    """One recorded flight, every ``sim.record_every``-th step; SI units; (T, ...) arrays."""

    t: np.ndarray  # [s]
    quad_pos: np.ndarray  # (T, 3) [m]
    quad_vel: np.ndarray  # (T, 3) [m/s]
    R: np.ndarray  # (T, 3, 3) attitude
    omega_body: np.ndarray  # (T, 3) body rates [rad/s]
    link_pos: np.ndarray  # (T, n, 3) link masses, last = payload [m]
    link_dir: np.ndarray  # (T, n, 3) q_i
    leader_pos: np.ndarray  # (T, 3) [m]
    leader_vel: np.ndarray  # (T, 3) [m/s]
    thrust: np.ndarray  # (T,) [N]
    torque: np.ndarray  # (T, 3) [N m]
    attitude_des: np.ndarray  # (T, 2) desired roll, pitch [rad]
    clearance: np.ndarray  # (T,) running minimum clearance [m]
    target: np.ndarray  # (3,) [m]
    cable_length: float  # [m]
    obstacles: Obstacles | None = None  # the scenario's obstacles (moving ones: centre + v t)

    @property
    def obstacle_xy(self) -> np.ndarray:
        """(T, K, 2) obstacle centres at every recorded time [m]."""
        o = self.obstacles if self.obstacles is not None else Obstacles.empty()
        return o.center[None, :, :] + self.t[:, None, None] * o.velocity[None, :, :]

    @property
    def payload_pos(self) -> np.ndarray:
        return self.link_pos[:, -1]

    @property
    def payload_error(self) -> np.ndarray:
        """e = r_t - r_payload (eq 25 components) [m]."""
        return self.target[None, :] - self.payload_pos

    @property
    def quad_error(self) -> np.ndarray:
        """Quadrotor position error to its final reference r_t - L e3 [m]."""
        return self.target[None, :] - np.array([0.0, 0.0, self.cable_length]) - self.quad_pos

    @property
    def tracking_error(self) -> np.ndarray:
        """Quadrotor error to the leader's reference r_p = r_leader - L e3 (eq 27) [m]."""
        return self.leader_pos - np.array([0.0, 0.0, self.cable_length]) - self.quad_pos

    @property
    def swing_angle(self) -> np.ndarray:
        """Angle of quadrotor->payload from the vertical (e3) [rad]."""
        d = self.payload_pos - self.quad_pos
        return np.arctan2(np.linalg.norm(d[:, :2], axis=1), d[:, 2])

    @property
    def euler(self) -> np.ndarray:
        """(T, 3) ZYX roll, pitch, yaw [rad]."""
        R = self.R
        return np.stack([np.arctan2(R[:, 2, 1], R[:, 2, 2]), -np.arcsin(np.clip(R[:, 2, 0], -1, 1)),
                         np.arctan2(R[:, 1, 0], R[:, 0, 0])], axis=1)


@dataclass
class BatchResult:
    """Per-particle outcome of :func:`simulate`; arrays of shape (N,)."""

    J: np.ndarray  # fitness, eq (24) (penalised for failures)
    status: np.ndarray  # int codes into STATUS
    t_end: np.ndarray  # [s] time the flight ended (early stop / failure / horizon)
    min_clearance: np.ndarray  # [m], capped at sim.clearance_cap
    settling_time: np.ndarray  # [s], NaN if not settled within settle_radius at the end
    max_swing: np.ndarray  # [rad]
    final_error: np.ndarray  # [m]
    max_tilt: np.ndarray  # [rad]
    path_length: np.ndarray  # payload path length [m]
    trajectories: dict[int, Trajectory] = field(default_factory=dict)

    @property
    def status_names(self) -> list[str]:
        return [STATUS[int(s)] for s in self.status]


def check_gains(gains, bounds=GAIN_BOUNDS) -> np.ndarray:
    """Validate a (N, 6) gain array [k_mx, k_my, k_mz, k_tx, k_ty, k_tz]."""
    g = np.asarray(gains, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    if g.ndim != 2 or g.shape[1] != 6:
        raise ValueError(f"gains must have shape (N, 6) for {GAIN_NAMES}, got {np.shape(gains)}")
    if g.shape[0] == 0:
        raise ValueError("gains must hold at least one particle (N >= 1)")
    if not np.all(np.isfinite(g)):
        raise ValueError("gains must be finite")
    lo, hi = bounds
    if np.any(g < lo) or np.any(g > hi):
        raise ValueError(f"gains must lie in [{lo}, {hi}] (paper §IV), got min {g.min():g}, max {g.max():g}")
    return np.ascontiguousarray(g)


def simulate(scenario: Scenario, gains, vehicle: VehicleParams | None = None, control: ControlParams | None = None,
             planner: LeaderParams | None = None, sim: SimConfig | None = None, record=(),
             gain_bounds=GAIN_BOUNDS) -> BatchResult:
    """Fly every gain vector of ``gains`` (N, 6) on ``scenario``; record the particles in ``record``."""
    vehicle = vehicle or VehicleParams()
    control = control or ControlParams()
    planner = planner or LeaderParams()
    sim = sim or SimConfig()
    g = check_gains(gains, gain_bounds)
    N = g.shape[0]
    record = [int(i) for i in record]
    for i in record:
        if not 0 <= i < N:
            raise ValueError(f"record indices must be in [0, {N}), got {i}")
    slot = np.full(N, -1, dtype=np.int64)
    for j, i in enumerate(dict.fromkeys(record)):
        slot[i] = j
    n = vehicle.n
    m = state_size(n)
    ncol = 14 + m
    nrec_rows = sim.steps // sim.record_every + 2
    rec = np.zeros((max(1, len(set(record))), nrec_rows if record else 0, ncol))
    out = np.zeros((N, _NOUT))
    obs = np.ascontiguousarray(scenario.obstacles.packed(), dtype=np.float64).reshape(-1, 10)
    _fly_batch(g, vehicle.packed(), control.position.packed(), control.attitude.packed(), planner.packed(),
               sim.packed(), obs, np.asarray(scenario.start, np.float64), np.asarray(scenario.target, np.float64),
               disturbance_series(sim), slot, rec, out)
    res = BatchResult(J=out[:, _J].copy(), status=out[:, _STATUS].astype(np.int64), t_end=out[:, _TEND].copy(),
                      min_clearance=out[:, _CLEAR].copy(), settling_time=out[:, _SETTLE].copy(),
                      max_swing=out[:, _SWING].copy(), final_error=out[:, _FERR].copy(),
                      max_tilt=out[:, _TILT].copy(), path_length=out[:, _PATH].copy())
    for i in dict.fromkeys(record):
        res.trajectories[i] = _trajectory(rec[slot[i], : int(out[i, _NREC])], vehicle, scenario)
    return res


def _trajectory(rows: np.ndarray, vehicle: VehicleParams, scenario: Scenario) -> Trajectory:
    n = vehicle.n
    m = state_size(n)
    sl = _plant.slices(n)
    S = rows[:, 1 : 1 + m]
    q = S[:, sl["q"]].reshape(-1, n, 3)
    l = np.asarray(vehicle.link_lengths)
    link_pos = S[:, None, 0:3] + np.cumsum(l[None, :, None] * q, axis=1)
    return Trajectory(
        t=rows[:, 0].copy(), quad_pos=S[:, 0:3].copy(), quad_vel=S[:, 3:6].copy(),
        R=S[:, sl["R"]].reshape(-1, 3, 3).copy(), omega_body=S[:, sl["Omega"]].copy(), link_pos=link_pos,
        link_dir=q.copy(), leader_pos=rows[:, 1 + m : 4 + m].copy(), leader_vel=rows[:, 4 + m : 7 + m].copy(),
        thrust=rows[:, 7 + m].copy(), torque=rows[:, 8 + m : 11 + m].copy(), attitude_des=rows[:, 11 + m : 13 + m].copy(),
        clearance=rows[:, 13 + m].copy(), target=np.asarray(scenario.target, float).copy(),
        cable_length=vehicle.cable_length, obstacles=scenario.obstacles,
    )


def make_fitness(scenario: Scenario, vehicle: VehicleParams | None = None, control: ControlParams | None = None,
                 planner: LeaderParams | None = None, sim: SimConfig | None = None, gain_bounds=GAIN_BOUNDS):
    """Batch fitness for the optimisers: (N, 6) gains -> (N,) J. Keeps the last BatchResult."""

    def fitness(gains: np.ndarray) -> np.ndarray:
        res = simulate(scenario, gains, vehicle, control, planner, sim, gain_bounds=gain_bounds)
        fitness.last = res
        return res.J

    fitness.last = None
    return fitness
