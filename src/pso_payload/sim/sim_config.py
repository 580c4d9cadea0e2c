"""Closed-loop simulation settings (§IV, the ``sim`` config group): step, horizon, termination,
penalties, safety limits, recording and disturbances.

Horizon (docs/model.md §5): ``horizon_mode`` fixed flies every scenario for ``horizon`` seconds;
scenario (the default) gives each scenario T = horizon_factor x t_line + horizon_settle, t_line the
time-optimal straight flight from its start to its target at the leader's limits
(limits.min_flight_time), rounded up to a whole HORIZON_GRID (:meth:`SimConfig.horizon_for`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .limits import min_flight_time
from .records import B1, I8, KernelRecord, kernel_field

DISTURBANCES = ("none", "constant", "gusts")
HORIZON_MODES = ("fixed", "scenario")
HORIZON_GRID = 0.1  # a scenario horizon is rounded up to a whole multiple of this [s] (a whole number of 10 / 1 ms steps)
# RK4 is stable for |lambda dt| < 2.78; the stiffest closed-loop pole of the default presets is
# ~60 rad/s, the cable's highest mode ~27 rad/s: dt above this bound is refused.
DT_MAX = 0.02


@dataclass(frozen=True)
class SimConfig(KernelRecord):
    """Integration, horizon, termination and penalty settings (SI units)."""

    KERNEL_DERIVED = (("record_stride", I8),)

    dt: float = kernel_field(0.01)  # step [s]: J within 0.3 % of dt = 1 ms on the paper layout (docs/model.md)
    horizon: float = 60.0  # [s] the horizon of horizon_mode fixed (paper_literal: 80); unused by scenario
    horizon_mode: str = "scenario"  # fixed: sim.horizon for every scenario; scenario: horizon_for (paper_literal: fixed)
    horizon_factor: float = 2.0  # scenario horizon = this x the straight-line time at the leader's limits ... [-]
    horizon_settle: float = 10.0  # ... + this [s]
    early_stop: bool = kernel_field(True, B1)  # stop a particle once settled (J completed analytically)
    stop_radius: float = kernel_field(0.01)  # settled for early stop: |e| below this [m] ... (paper_literal: 0.05)
    stop_speed: float = kernel_field(0.01)  # ... payload speed below this [m/s] ... (paper_literal: 0.05)
    stop_hold: float = kernel_field(2.0)  # ... for this long [s]
    settle_radius: float = kernel_field(0.25)  # settling time: last time |e| > this [m]
    tilt_limit: float = kernel_field(1.2)  # diverged beyond this tilt [rad]
    position_limit: float = kernel_field(1e4)  # diverged beyond this |x| [m]
    clearance_cap: float = kernel_field(10.0)  # min clearance is reported up to this value [m]
    penalty_scale: float = kernel_field(1.0)  # failure penalty in units of the do-nothing cost |e0| T^2 / 2
    disturbance: str = "none"  # none | constant | gusts
    force_dis: tuple[float, float, float] = (0.0, 0.0, 0.0)  # constant / mean F_dis [N]
    torque_dis: tuple[float, float, float] = (0.0, 0.0, 0.0)  # constant / mean tau_dis [N m]
    gust_std: float = 0.5  # std of the gust force (Ornstein-Uhlenbeck) [N]
    gust_tau: float = 2.0  # gust correlation time [s]
    disturbance_seed: int = 0  # the same gusts for every particle (common random numbers)
    record_every: int = 4  # recorded trajectories keep every k-th step
    collision_margin: float = kernel_field(0.5)  # a clearance below this counts as a collision [m] (paper_literal: 0)
    swing_limit: float = kernel_field(0.7)  # a swing angle beyond this fails the flight (status swing) [rad] (paper_literal: inf)
    ground: bool = kernel_field(True, B1)  # the ground z = 0 is a surface the vehicle must not cross (collision) (paper_literal: false)
    ground_tolerance: float = kernel_field(1e-3)  # ... deeper than this below it [m]
    max_record_rows: int = 20000  # a recorded flight keeps at most this many rows (record_every is raised)

    def __post_init__(self) -> None:
        if not isinstance(self.dt, (int, float)) or not (0 < self.dt <= DT_MAX):
            raise ValueError(f"sim.dt must be in (0, {DT_MAX}] s (RK4 stability and accuracy), got {self.dt!r}")
        if not (self.horizon > self.dt) or not math.isfinite(self.horizon):
            raise ValueError(f"sim.horizon must be finite and > sim.dt, got {self.horizon!r}")
        if self.horizon_mode not in HORIZON_MODES:
            raise ValueError(f"sim.horizon_mode must be one of {HORIZON_MODES}, got {self.horizon_mode!r}")
        f = self.horizon_factor
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (math.isfinite(f) and 1.0 <= f <= 100.0):
            raise ValueError(f"sim.horizon_factor must be a number in [1, 100] (a horizon shorter than the leader's "
                             f"straight flight cannot be flown), got {f!r}")
        ts = self.horizon_settle
        if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not (math.isfinite(ts) and 0.0 <= ts <= 1e4):
            raise ValueError(f"sim.horizon_settle must be a number in [0, 1e4] s, got {ts!r}")
        if self.disturbance not in DISTURBANCES:
            raise ValueError(f"sim.disturbance must be one of {DISTURBANCES}, got {self.disturbance!r}")
        for name in ("stop_radius", "stop_speed", "stop_hold", "settle_radius", "tilt_limit", "position_limit",
                     "clearance_cap", "gust_tau"):
            v = getattr(self, name)
            if not (v > 0) or not math.isfinite(v):
                raise ValueError(f"sim.{name} must be a finite number > 0, got {v!r}")
        if not (0 <= self.collision_margin < self.clearance_cap):
            raise ValueError(f"sim.collision_margin must be in [0, sim.clearance_cap) m, got {self.collision_margin!r}")
        # penalty: a failed flight costs penalty_scale x the do-nothing cost; beyond 1e6 it carries no
        # more ranking information and sums of such values approach overflow
        for name, hi, unit in (("penalty_scale", 1e6, ""), ("gust_std", math.inf, " [N]")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and 0 <= v <= hi):
                allowed = f"in [0, {hi:g}]" if math.isfinite(hi) else ">= 0"
                raise ValueError(f"sim.{name} must be a finite number {allowed}{unit}, got {v!r}")
        seed = self.disturbance_seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not (0 <= seed <= 2**63 - 1):
            raise ValueError(f"sim.disturbance_seed must be an integer in [0, 2**63 - 1] (numpy's default_rng "
                             f"takes integers >= 0; stored as int64), got {seed!r}")
        for name in ("force_dis", "torque_dis"):
            v = tuple(getattr(self, name))
            if len(v) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
                raise ValueError(f"sim.{name} must be 3 finite numbers (x, y, z) [N or N m], got {v!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if not isinstance(self.record_every, int) or self.record_every < 1:
            raise ValueError(f"sim.record_every must be an integer >= 1, got {self.record_every!r}")
        check_safety_fields(self)

    @property
    def steps(self) -> int:
        """Steps of the fixed horizon (horizon_mode fixed; scenario: steps_of(horizon_for(...)))."""
        return self.steps_of(self.horizon)

    def steps_of(self, horizon: float) -> int:
        """Steps of dt in a flight of ``horizon`` seconds (the kernel's own rounding)."""
        return int(round(horizon / self.dt))

    def horizon_for(self, distance: float, v_max: float, a_max: float) -> float:
        """The horizon T [s] of a scenario whose start is ``distance`` [m] from its target, the leader limited
        to v_max [m/s] and a_max [m/s^2]: sim.horizon (fixed), or horizon_factor x the straight-line time
        + horizon_settle, rounded up to a whole HORIZON_GRID (scenario). ValueError if T <= dt."""
        if self.horizon_mode == "fixed":
            return self.horizon
        t = self.horizon_factor * min_flight_time(distance, v_max, a_max) + self.horizon_settle
        T = math.ceil(t / HORIZON_GRID - 1e-9) / round(1.0 / HORIZON_GRID)
        if not (math.isfinite(T) and T > self.dt):
            raise ValueError(f"the scenario horizon sim.horizon_factor x {min_flight_time(distance, v_max, a_max):g} s "
                             f"+ sim.horizon_settle = {T:g} s must be finite and > sim.dt = {self.dt:g} s; raise "
                             "sim.horizon_settle (a leader without limits needs no time for the straight line)")
        return T

    @property
    def record_stride(self) -> int:
        """Steps between recorded rows of the fixed horizon: record_stride_of(steps)."""
        return self.record_stride_of(self.steps)

    def record_stride_of(self, steps: int) -> int:
        """Steps between recorded rows: record_every, raised so a flight of ``steps`` has at most max_record_rows rows."""
        return max(self.record_every, -(-(steps + 1) // self.max_record_rows))


def check_safety_fields(sim: SimConfig) -> None:
    """Swing limit, ground and recording bound (ValueError naming the key)."""
    lim = sim.swing_limit
    if isinstance(lim, bool) or not isinstance(lim, (int, float)) or not (0 < lim <= math.pi or lim == math.inf):
        raise ValueError(f"sim.swing_limit must be in (0, pi] rad or inf (no limit), got {lim!r}")
    if not isinstance(sim.ground, bool):
        raise ValueError(f"sim.ground must be true or false, got {sim.ground!r}")
    if isinstance(sim.ground_tolerance, bool) or not isinstance(sim.ground_tolerance, (int, float)) or not (
            math.isfinite(sim.ground_tolerance) and sim.ground_tolerance >= 0):
        raise ValueError(f"sim.ground_tolerance must be a finite number >= 0 [m], got {sim.ground_tolerance!r}")
    if isinstance(sim.max_record_rows, bool) or not isinstance(sim.max_record_rows, int) or sim.max_record_rows < 2:
        raise ValueError(f"sim.max_record_rows must be an integer >= 2, got {sim.max_record_rows!r}")


def disturbance_series(sim: SimConfig, seed: int | None = None, steps: int | None = None) -> np.ndarray:
    """(S, 6) rows [F_dis, tau_dis] per step; S = 1 for none/constant, else ``steps`` (None: sim.steps). OU gusts
    seeded by ``seed`` (None: sim.disturbance_seed); a longer series has the shorter one as its prefix."""
    base = np.array([*sim.force_dis, *sim.torque_dis], dtype=np.float64)
    if sim.disturbance == "none":
        return np.zeros((1, 6))
    if sim.disturbance == "constant":
        return base[None, :]
    from scipy.signal import lfilter  # imported here: scipy.signal is slow to import

    steps = sim.steps if steps is None else int(steps)
    rng = np.random.default_rng(sim.disturbance_seed if seed is None else seed)
    a = math.exp(-sim.dt / sim.gust_tau)
    noise = rng.standard_normal((steps, 3)) * sim.gust_std * math.sqrt(1 - a * a)
    noise[0] = 0.0  # calm at t = 0
    g = lfilter([1.0], [1.0, -a], noise, axis=0)  # g[k] = a g[k-1] + noise[k]
    out = np.tile(base, (steps, 1))
    out[:, :3] += g
    return out
