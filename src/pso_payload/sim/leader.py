"""Improved artificial potential field (IAPF) virtual leader (paper §III.A.1, eqs 13-19).

The leader is a virtual *payload* point r_l. Attraction (14): F_att = -k_t (r_l - r_t).
Repulsion (15)-(18), per obstacle within rho_0, with the goal-distance factor rho_g^n
(Ge & Cui), rho = signed distance to the obstacle surface, rho_g = |r_l - r_t|::

    U_rep = 1/2 (1/rho - 1/rho_0)^2 rho_g^n
    F_rep = k_m [ (1/rho - 1/rho_0) rho_g^n / rho^2 grad(rho)
                  - n/2 (1/rho - 1/rho_0)^2 rho_g^(n-2) (r_l - r_t) ]

k_t, k_m are per-axis (diagonal) gains [1/s^2]; with diagonal k_m the force is k_m applied to the
gradient of the scalar potential above. The leader model replaces eq (19) r'' = F by
r'' = sat_a(F - c r') with a speed limit |r'| <= v_max (c = 0, no limits gives eq 19 as printed).
See docs/model.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .obstacles import cull_key, distances, lower_bound, signed_distance
from .records import B1, I8, KernelRecord, choice_code, kernel_field
from .shaper import SHAPERS
from .tuned import TUNABLE, column_of

N_EXPONENTS = (0.0, 0.5, 1.0, 2.0)
FEEDBACK = ("leader", "vehicle")
CBF_GAMMA_MAX = 50.0  # [1/s] = 1 / sim.DT_MAX: 1 - gamma dt >= 0 at every allowed step


@dataclass(frozen=True)
class LeaderParams(KernelRecord):
    """IAPF and leader-dynamics parameters (SI units)."""

    rho0: float = kernel_field(5.0)  # obstacle influence distance rho_0 [m]
    n_exp: float = kernel_field(1.0)  # goal-distance exponent n, one of 0, 0.5, 1, 2
    damping: float = kernel_field(1.0)  # leader damping c [1/s]; 0 = eq (19) as printed
    v_max: float = kernel_field(3.0)  # leader speed limit [m/s]; inf = none (paper_literal: 2; docs/model.md, leader limits)
    a_max: float = kernel_field(3.36)  # leader acceleration limit [m/s^2] = limits.leader_acceleration_limit (paper_literal: 2)
    rho_min: float = kernel_field(0.05)  # floor on rho in the 1/rho terms [m] (keeps the force finite inside)
    stuck_speed: float = kernel_field(0.02)  # leader slower than this ... [m/s]
    stuck_time: float = kernel_field(5.0)  # ... for this long [s] ...
    stuck_radius: float = kernel_field(1.0)  # ... while farther than this from the target [m] = stuck
    # field at the payload estimated from the vehicle (r_q + L e3), or at the leader (paper_literal); the record
    # holds its index in FEEDBACK (0 the leader, 1 the vehicle)
    feedback: str = kernel_field("vehicle", I8, convert=choice_code(FEEDBACK))
    # planner options beyond the paper (issue 20, docs/model.md §16), all off by default:
    whole_body: bool = kernel_field(False, B1)  # repulsion from the most critical of quadrotor, cable and payload
    cbf: bool = kernel_field(False, B1)  # CBF safety filter on the leader's velocity (sim/cbf.py)
    cbf_gamma: float = kernel_field(1.0)  # CBF rate gamma [1/s]: dh/dt >= -gamma (h - margin)
    cbf_margin: float = kernel_field(0.8)  # CBF margin [m] on the body clearance h (sim.collision_margin + tracking)
    # ZV input shaper on the leader's reference at the cable's first mode (sim/shaper.py); index in SHAPERS
    shaper: str = kernel_field("none", I8, convert=choice_code(SHAPERS))
    # planner parameters the optimisers tune beside the six gains (issue 20 item 2, sim/tuned.py): names out of
    # tuned.TUNABLE, gain-vector columns 6, 7, ... in this order; empty = the six-gain problem (bitwise)
    tune: tuple[str, ...] = ()
    cbf_gamma_bounds: tuple[float, float] = TUNABLE["cbf_gamma"][1]  # its search box when tuned [1/s]
    cbf_margin_bounds: tuple[float, float] = TUNABLE["cbf_margin"][1]  # its search box when tuned [m]

    KERNEL_DERIVED = (("tune_cbf_gamma", I8), ("tune_cbf_margin", I8))

    @property
    def tune_cbf_gamma(self) -> int:
        """Gain-vector column of cbf_gamma, -1 = not tuned (the record's cbf_gamma is flown)."""
        return column_of(self.tune, "cbf_gamma")

    @property
    def tune_cbf_margin(self) -> int:
        """Gain-vector column of cbf_margin, -1 = not tuned (the record's cbf_margin is flown)."""
        return column_of(self.tune, "cbf_margin")

    @property
    def tune_bounds(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(lower, upper) of the tuned parameters, in ``tune`` order (their units)."""
        b = [getattr(self, f"{name}_bounds") for name in self.tune]
        return tuple(x[0] for x in b), tuple(x[1] for x in b)

    def __post_init__(self) -> None:
        self._check_tune()
        if self.shaper not in SHAPERS:
            raise ValueError(f"planner.shaper must be one of {SHAPERS}, got {self.shaper!r}")
        for name in ("whole_body", "cbf"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"planner.{name} must be true or false, got {getattr(self, name)!r}")
        g = self.cbf_gamma
        if isinstance(g, bool) or not isinstance(g, (int, float)) or not (0 < g <= CBF_GAMMA_MAX):
            raise ValueError(f"planner.cbf_gamma must be a number in (0, {CBF_GAMMA_MAX:g}] 1/s, got {g!r}")
        m = self.cbf_margin
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not (math.isfinite(m) and m >= 0):
            raise ValueError(f"planner.cbf_margin must be a finite number >= 0 [m], got {m!r}")
        if self.feedback not in FEEDBACK:
            raise ValueError(f"planner.feedback must be one of {FEEDBACK}, got {self.feedback!r}")
        if self.n_exp not in N_EXPONENTS:
            raise ValueError(f"planner.n_exp must be one of {N_EXPONENTS}, got {self.n_exp!r}")
        for name in ("rho0", "rho_min", "v_max", "a_max", "stuck_time", "stuck_radius"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or math.isnan(v) or v <= 0:
                raise ValueError(f"planner.{name} must be a number > 0, got {v!r}")
        for name in ("damping", "stuck_speed"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"planner.{name} must be a finite number >= 0, got {v!r}")
        if self.rho_min >= self.rho0:
            raise ValueError(f"planner.rho_min ({self.rho_min}) must be < planner.rho0 ({self.rho0})")

    def _check_tune(self) -> None:
        """planner.tune: known names, each once, its option on; the bounds a valid box of valid values."""
        tune = self.tune
        if isinstance(tune, str) or not isinstance(tune, (tuple, list)):
            raise ValueError(f"planner.tune must be a list of names out of {list(TUNABLE)}, got {tune!r}")
        object.__setattr__(self, "tune", tuple(tune))
        for name in self.tune:
            if name not in TUNABLE:
                raise ValueError(f"planner.tune: unknown parameter {name!r}; allowed: {list(TUNABLE)} "
                                 "(a list, empty = the six gains only)")
            option = TUNABLE[name][0]
            if not getattr(self, option):
                raise ValueError(f"planner.tune names {name!r} but planner.{option} is false; allowed with "
                                 f"planner.{option}=false: the parameters of the options that are on "
                                 f"(out of {list(TUNABLE)})")
        if len(set(self.tune)) != len(self.tune):
            raise ValueError(f"planner.tune names a parameter twice: {list(self.tune)}; allowed: each of "
                             f"{list(TUNABLE)} at most once")
        for name, (_, _, unit) in TUNABLE.items():
            key = f"{name}_bounds"
            b = getattr(self, key)
            ok = isinstance(b, (tuple, list)) and len(b) == 2 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in b)
            if not ok or not 0 < b[0] < b[1] or (name == "cbf_gamma" and b[1] > CBF_GAMMA_MAX):
                top = f"{CBF_GAMMA_MAX:g}" if name == "cbf_gamma" else "inf"
                raise ValueError(f"planner.{key} must be [lower, upper] with 0 < lower < upper <= {top} [{unit}] "
                                 f"(lower > 0: searched in log10 under optim.space=log), got {b!r}")
            object.__setattr__(self, key, tuple(float(x) for x in b))


@njit(cache=True, error_model="numpy")
def repulsion_coefficients(d, rg, lp):
    """(c1, c2) of one obstacle's repulsion, eqs (16)-(18): F_rep = k_m (c1 grad(rho) - c2 (r_l - r_t)) for the
    clearance ``d`` [m] (floored at rho_min) and the goal distance ``rg`` [m]; c2 = 0 for n = 0 or rg <= 1e-9 m."""
    rho = d if d > lp.rho_min else lp.rho_min
    a = 1.0 / rho - 1.0 / lp.rho0
    n = lp.n_exp
    if n == 0.0:
        return a / (rho * rho), 0.0
    return a / (rho * rho) * rg**n, 0.5 * n * a * a * rg ** (n - 2.0) if rg > 1e-9 else 0.0


@njit(cache=True, error_model="numpy")
def iapf_force(px, py, pz, tx, ty, tz, gains, obs, t, lp):
    """Total IAPF force per unit mass at the leader position [m/s^2], eqs (14)-(18).

    gains = [k_mx, k_my, k_mz, k_tx, k_ty, k_tz]; obs = packed obstacles (Obstacles.packed());
    lp = a LeaderParams record. Returns (Fx, Fy, Fz).
    """
    rho0 = lp.rho0
    ex = px - tx
    ey = py - ty
    ez = pz - tz
    rg = math.sqrt(ex * ex + ey * ey + ez * ez)
    rx = 0.0
    ry = 0.0
    rz = 0.0
    for k in range(obs.shape[0]):
        if lower_bound(obs, k, t, px, py) > rho0:
            continue
        d, gx, gy, gz = signed_distance(obs, k, t, px, py, pz)
        if d > rho0:
            continue
        c1, c2 = repulsion_coefficients(d, rg, lp)
        rx += c1 * gx - c2 * ex
        ry += c1 * gy - c2 * ey
        rz += c1 * gz - c2 * ez
    Fx = gains[0] * rx - gains[3] * ex
    Fy = gains[1] * ry - gains[4] * ey
    Fz = gains[2] * rz - gains[5] * ez
    return Fx, Fy, Fz


@njit(cache=True, error_model="numpy", _nrt=False)
def iapf_force_culled(px, py, pz, tx, ty, tz, gains, obs, t, lp, key, spd, travel):
    """:func:`iapf_force` (the same force, bitwise) with the obstacle cull (obstacles.cull_key): obstacle k is
    skipped without computing its lower bound while ``key[k] - spd[k] t - travel`` > rho_0; else its lower
    bound is computed as there and its key refreshed."""
    rho0 = lp.rho0
    ex = px - tx
    ey = py - ty
    ez = pz - tz
    rg = math.sqrt(ex * ex + ey * ey + ez * ez)
    rx = 0.0
    ry = 0.0
    rz = 0.0
    for k in range(obs.shape[0]):
        if key[k] - spd[k] * t - travel > rho0:
            continue
        lb = lower_bound(obs, k, t, px, py)
        key[k] = cull_key(obs, k, t, px, py, lb, spd[k], travel)
        if lb > rho0:
            continue
        d, gx, gy, gz = signed_distance(obs, k, t, px, py, pz)
        if d > rho0:
            continue
        c1, c2 = repulsion_coefficients(d, rg, lp)
        rx += c1 * gx - c2 * ex
        ry += c1 * gy - c2 * ey
        rz += c1 * gz - c2 * ez
    Fx = gains[0] * rx - gains[3] * ex
    Fy = gains[1] * ry - gains[4] * ey
    Fz = gains[2] * rz - gains[5] * ez
    return Fx, Fy, Fz


@njit(cache=True, error_model="numpy")
def clip_norm(x, y, z, limit):
    """The vector scaled down to norm ``limit`` if it is longer."""
    n = math.sqrt(x * x + y * y + z * z)
    if n > limit:
        s = limit / n
        return x * s, y * s, z * s
    return x, y, z


@njit(cache=True, error_model="numpy")
def leader_step(lead, F, lp, dt):
    """Advance the leader state lead = [x, y, z, vx, vy, vz] in place by dt (semi-implicit Euler).

    r'' = sat_{a_max}(F - c r'), |r'| <= v_max. Returns the effective acceleration (ax, ay, az).
    """
    vx, vy, vz = commanded_velocity(lead, F, lp, dt)
    return move(lead, vx, vy, vz, dt)


@njit(cache=True, error_model="numpy")
def commanded_velocity(lead, F, lp, dt):
    """The leader's next velocity [m/s] before any filter: r' + dt sat_{a_max}(F - c r'), limited to v_max."""
    c = lp.damping
    ax, ay, az = clip_norm(F[0] - c * lead[3], F[1] - c * lead[4], F[2] - c * lead[5], lp.a_max)
    return clip_norm(lead[3] + ax * dt, lead[4] + ay * dt, lead[5] + az * dt, lp.v_max)


@njit(cache=True, error_model="numpy")
def move(lead, vx, vy, vz, dt):
    """Set the leader's velocity to (vx, vy, vz) [m/s] and advance its position by dt [s]; returns the
    effective acceleration (the change of velocity over dt) [m/s^2]."""
    eax = (vx - lead[3]) / dt
    eay = (vy - lead[4]) / dt
    eaz = (vz - lead[5]) / dt
    lead[3] = vx
    lead[4] = vy
    lead[5] = vz
    lead[0] += vx * dt
    lead[1] += vy * dt
    lead[2] += vz * dt
    return eax, eay, eaz


# --------------------------------------------------------------------------- numpy versions


def potential(points: np.ndarray, target, obstacles, t: float, params: LeaderParams, gains) -> np.ndarray:
    """Scalar potentials per point: (U_att with k_t, U_rep without k_m) for gradient checks.

    Returns (U_att (P,), U_rep (P,)) with U_att = 1/2 sum_a k_ta (r_a - r_ta)^2 and
    U_rep = sum_obstacles 1/2 (1/rho - 1/rho0)^2 rho_g^n (unit gain, eq 15).
    """
    pts = np.atleast_2d(points)
    e = pts - np.asarray(target)
    u_att = 0.5 * np.sum(np.asarray(gains)[3:] * e * e, axis=1)
    rg = np.linalg.norm(e, axis=1)
    d = distances(obstacles, t, pts)  # (P, K)
    rho = np.maximum(d, params.rho_min)
    a = np.where(d <= params.rho0, 1.0 / rho - 1.0 / params.rho0, 0.0)
    u_rep = np.sum(0.5 * a * a, axis=1) * rg**params.n_exp
    return u_att, u_rep


def force(point, target, obstacles, t: float, params: LeaderParams, gains) -> np.ndarray:
    """IAPF force at one point [m/s^2] (wraps the numba kernel)."""
    p = np.asarray(point, dtype=np.float64)
    tg = np.asarray(target, dtype=np.float64)
    return np.array(iapf_force(p[0], p[1], p[2], tg[0], tg[1], tg[2], np.asarray(gains, dtype=np.float64),
                               obstacles.packed(), float(t), params.record()))
