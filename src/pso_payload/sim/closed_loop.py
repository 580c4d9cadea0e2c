"""Closed-loop simulation API: fly a batch of IAPF gain vectors on a scenario (paper §III-§IV).

:func:`simulate` validates the gains, builds the kernel's named records once and runs
``kernel.fly_batch`` (one parallel numba call over the swarm); :func:`make_fitness` wraps it as
the optimisers' batched fitness (N, 6) -> (N,). Recorded flights come back as
:class:`Trajectory` (SI units).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import plant as _plant
from .control import ControlParams
from .kernel import FLIGHT_DTYPE, fly_batch, record_dtype
from .layouts import Scenario
from .leader import LeaderParams
from .obstacles import Obstacles
from .plant import VehicleParams
from .records import kernel_params
from .settings import GAIN_BOUNDS, GAIN_NAMES, STATUS, SimConfig, disturbance_series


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
    nrec_rows = sim.steps // sim.record_every + 2
    rec = np.zeros((max(1, len(set(record))), nrec_rows if record else 0), dtype=record_dtype(vehicle.n))
    out = np.zeros(N, dtype=FLIGHT_DTYPE)
    params = kernel_params(vehicle, control, planner, sim)
    fly_batch(g, params, scenario.obstacles.packed(), np.asarray(scenario.start, np.float64),
              np.asarray(scenario.target, np.float64), disturbance_series(sim), slot, rec, out)
    res = BatchResult(J=out["J"].copy(), status=out["status"].copy(), t_end=out["t_end"].copy(),
                      min_clearance=out["min_clearance"].copy(), settling_time=out["settling_time"].copy(),
                      max_swing=out["max_swing"].copy(), final_error=out["final_error"].copy(),
                      max_tilt=out["max_tilt"].copy(), path_length=out["path_length"].copy())
    for i in dict.fromkeys(record):
        res.trajectories[i] = _trajectory(rec[slot[i], : int(out["n_rec"][i])], vehicle, scenario)
    return res


def _trajectory(rows: np.ndarray, vehicle: VehicleParams, scenario: Scenario) -> Trajectory:
    n = vehicle.n
    sl = _plant.slices(n)
    S = rows["state"]
    q = S[:, sl["q"]].reshape(-1, n, 3)
    l = np.asarray(vehicle.link_lengths)
    link_pos = S[:, None, 0:3] + np.cumsum(l[None, :, None] * q, axis=1)
    return Trajectory(
        t=rows["t"].copy(), quad_pos=S[:, 0:3].copy(), quad_vel=S[:, 3:6].copy(),
        R=S[:, sl["R"]].reshape(-1, 3, 3).copy(), omega_body=S[:, sl["Omega"]].copy(), link_pos=link_pos,
        link_dir=q.copy(), leader_pos=rows["leader"][:, 0:3].copy(), leader_vel=rows["leader"][:, 3:6].copy(),
        thrust=rows["thrust"].copy(), torque=rows["torque"].copy(), attitude_des=rows["attitude_des"].copy(),
        clearance=rows["clearance"].copy(), target=np.asarray(scenario.target, float).copy(),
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
