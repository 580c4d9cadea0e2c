"""Closed-loop simulation API: fly gain vectors on scenarios (paper §III-§IV).

:func:`simulate` validates the gains, packs the scenarios (:func:`pack`: obstacles, start, target,
initial state, disturbances) and builds the kernel's named records once, then runs
``kernel.fly_batch``: one parallel numba call over scenarios x particles. :class:`Setup` bundles
everything a flight reads besides the gains and the scenario. Recorded flights come back as
:class:`Trajectory` (SI units). The optimisers' fitness (one or many scenarios) is fitness.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import plant as _plant
from .control import ControlParams
from .cost import CostConfig
from .jit_cache import compiling
from .kernel import FLIGHT_DTYPE, fly_batch, record_dtype
from .kernel_lanes import fly_lanes, lanes_fly, shares_for
from .leader import LeaderParams
from .obstacles import OBSTACLE_DTYPE, Obstacles
from .plant import VehicleParams, hanging_state
from .gains import GAIN_BOUNDS, GAIN_NAMES
from .tuned import gain_names
from .records import kernel_params
from .scenario import Scenario
from .sim_config import SimConfig, disturbance_series
from .statuses import STATUS

KERNELS = ("lanes", "scalar")  # simulate's kernel choice: the lane kernel (default) or the scalar reference


@dataclass(frozen=True)
class Setup:
    """Vehicle, controllers, planner, simulation and cost settings of a flight (defaults: the dataclasses')."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    control: ControlParams = field(default_factory=ControlParams)
    planner: LeaderParams = field(default_factory=LeaderParams)
    sim: SimConfig = field(default_factory=SimConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    # plant RK4 steps per control step of sim.dt, the controllers and the leader held over all of them: 1 in every
    # job; > 1 only to measure the integration error alone (assess.fine_plant_setup, docs/model.md §10)
    substeps: int = 1

    def __post_init__(self):
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, (int, np.integer)) or self.substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1 (plant steps per control step), got {self.substeps!r}")

    def params(self) -> np.ndarray:
        """The kernel's nested named record (records.kernel_params)."""
        return kernel_params(self.vehicle, self.control, self.planner, self.sim, self.cost, int(self.substeps))


@dataclass(frozen=True)
class Packed:
    """Scenarios as the kernel reads them (S scenarios): built once, flown many times."""

    scenarios: tuple
    obstacles: np.ndarray  # (S, K_max) OBSTACLE_DTYPE
    n_obstacles: np.ndarray  # (S,) int64
    start: np.ndarray  # (S, 3) [m]
    target: np.ndarray  # (S, 3) [m]
    init: np.ndarray  # (S, 18 + 6n) initial plant states
    dist: np.ndarray  # (S, T, 6) [F_dis, tau_dis] per step (T = 1: constant; else the longest horizon's steps)
    horizon: np.ndarray  # (S,) each scenario's horizon [s] (sim.horizon_for)

    @property
    def size(self) -> int:
        return len(self.scenarios)


def horizons(scenarios, setup: Setup) -> np.ndarray:
    """(S,) horizon [s] of each scenario: sim.horizon_for its start-target distance at the planner's limits."""
    sim, lp = setup.sim, setup.planner
    return np.array([sim.horizon_for(float(np.linalg.norm(np.asarray(sc.target, np.float64)
                                                          - np.asarray(sc.start, np.float64))), lp.v_max, lp.a_max)
                     for sc in scenarios], dtype=np.float64)


def pack(scenarios, setup: Setup) -> Packed:
    """Pack one Scenario or a sequence of them for ``setup`` (its vehicle, horizon and disturbance settings)."""
    scenarios = (scenarios,) if isinstance(scenarios, Scenario) else tuple(scenarios)
    if not scenarios or not all(isinstance(s, Scenario) for s in scenarios):
        raise ValueError("scenarios must be a Scenario or a non-empty sequence of Scenarios")
    veh, sim = setup.vehicle, setup.sim
    S = len(scenarios)
    kmax = max(s.obstacles.n for s in scenarios)
    obs = np.zeros((S, max(kmax, 1)), dtype=OBSTACLE_DTYPE)
    n_obs = np.zeros(S, dtype=np.int64)
    init = np.zeros((S, _plant.state_size(veh.n)))
    horizon = horizons(scenarios, setup)
    steps = max(sim.steps_of(h) for h in horizon)  # every series covers the longest horizon (a shorter one: its prefix)
    series = []
    for j, sc in enumerate(scenarios):
        n_obs[j] = sc.obstacles.n
        obs[j, : sc.obstacles.n] = sc.obstacles.packed()
        if sc.initial_state is None:
            init[j] = hanging_state(veh, np.asarray(sc.start, np.float64) - np.array([0.0, 0.0, veh.cable_length]))
        elif sc.initial_state.size != init.shape[1]:
            raise ValueError(f"scenario {sc.name!r}: initial_state has size {sc.initial_state.size}, the vehicle "
                             f"({veh.n} links) needs {init.shape[1]}")
        else:
            init[j] = sc.initial_state
        series.append(disturbance_series(sim, sc.disturbance_seed, steps))
    T = max(len(d) for d in series)
    dist = np.stack([np.repeat(d, T, axis=0) if len(d) == 1 else d for d in series]) if T > 1 else np.stack(series)
    return Packed(scenarios=scenarios, obstacles=obs, n_obstacles=n_obs,
                  start=np.array([s.start for s in scenarios], dtype=np.float64),
                  target=np.array([s.target for s in scenarios], dtype=np.float64), init=init,
                  dist=np.ascontiguousarray(dist, dtype=np.float64), horizon=horizon)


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
    """Per-flight outcome of :func:`simulate`; arrays of shape (N,) (one scenario) or (S, N)."""

    FIELDS = ("J", "status", "t_end", "min_clearance", "settling_time", "max_swing", "final_error", "max_tilt",
              "path_length", "barrier", "swing_cost", "horizon")

    J: np.ndarray  # the cost (sim/cost.py; penalised for failures, and timeouts under delivery; lower bound if pruned)
    status: np.ndarray  # int codes into STATUS
    t_end: np.ndarray  # [s] time the flight ended (early stop / failure / horizon)
    min_clearance: np.ndarray  # [m], capped at sim.clearance_cap
    settling_time: np.ndarray  # [s], NaN if not settled within settle_radius at the end
    max_swing: np.ndarray  # [rad]
    final_error: np.ndarray  # [m]
    max_tilt: np.ndarray  # [rad]
    path_length: np.ndarray  # payload path length [m]
    barrier: np.ndarray  # int b dt [s] (safe: clearance + swing; delivery: clearance)
    swing_cost: np.ndarray  # swing_weight x b(peak swing) [m s^2] (delivery; in J)
    horizon: np.ndarray  # the flight's horizon [s] (its scenario's)
    trajectories: dict = field(default_factory=dict)  # particle i (one scenario) or (scenario j, particle i)

    @property
    def status_names(self) -> list[str]:
        return [STATUS[int(s)] for s in np.ravel(self.status)]


def check_gains(gains, bounds=GAIN_BOUNDS, planner: LeaderParams | None = None) -> np.ndarray:
    """Validate a (N, 6 + m) gain array: [k_mx, k_my, k_mz, k_tx, k_ty, k_tz], then the m parameters of
    ``planner.tune`` (tuned.py; m = 0 without ``planner``). ``bounds`` (lower, upper): scalars (the six
    gains; the tuned parameters then lie in the planner's ``*_bounds``) or one value per column."""
    tune = planner.tune if planner is not None else ()
    names = gain_names(tune)
    g = np.asarray(gains, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    if g.ndim != 2 or g.shape[1] != len(names):
        raise ValueError(f"gains must have shape (N, {len(names)}) for {names}, got {np.shape(gains)}")
    if g.shape[0] == 0:
        raise ValueError("gains must hold at least one particle (N >= 1)")
    if not np.all(np.isfinite(g)):
        raise ValueError("gains must be finite")
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    if lo.ndim == 0 and hi.ndim == 0:
        t_lo, t_hi = planner.tune_bounds if tune else ((), ())
        lo = np.concatenate([np.full(len(GAIN_NAMES), float(lo)), t_lo])
        hi = np.concatenate([np.full(len(GAIN_NAMES), float(hi)), t_hi])
    bad = (g < lo) | (g > hi)
    if np.any(bad):
        k = int(np.argmax(bad.any(axis=0)))
        raise ValueError(f"gains must lie in their box (paper §IV: [0.001, 1]); {names[k]} must be in "
                         f"[{float(lo[k])}, {float(hi[k])}], got min {g[:, k].min():g}, max {g[:, k].max():g}")
    return np.ascontiguousarray(g)


def simulate(scenario, gains, vehicle: VehicleParams | None = None, control: ControlParams | None = None,
             planner: LeaderParams | None = None, sim: SimConfig | None = None, record=(),
             gain_bounds=GAIN_BOUNDS, cost: CostConfig | None = None, bound=None, setup: Setup | None = None,
             packed: Packed | None = None, kernel: str = "lanes") -> BatchResult:
    """Fly every gain vector of ``gains`` (N, 6 + m: the six gains, then planner.tune's m) on ``scenario``
    (one Scenario: results of shape (N,);
    a sequence of S: shape (S, N)); record the particles in ``record`` (on every scenario).

    ``bound``: per-flight pruning bounds, broadcast to (S, N) (None = inf, never pruned). ``setup``
    replaces the separate settings; ``packed`` (from :func:`pack`) skips packing the scenarios again.
    ``kernel``: ``lanes`` (kernel_lanes.fly_lanes where it has a lane step for the link count, else the scalar
    kernel) or ``scalar`` (kernel.fly_batch, the reference); both give bitwise the same results.
    """
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    setup = setup or Setup(vehicle or VehicleParams(), control or ControlParams(), planner or LeaderParams(),
                           sim or SimConfig(), cost or CostConfig())
    packed = packed or pack(scenario, setup)
    single = isinstance(scenario, Scenario) or scenario is None and packed.size == 1
    g = check_gains(gains, gain_bounds, setup.planner)
    N, S = g.shape[0], packed.size
    record = list(dict.fromkeys(int(i) for i in record))
    for i in record:
        if not 0 <= i < N:
            raise ValueError(f"record indices must be in [0, {N}), got {i}")
    slot = np.full((S, N), -1, dtype=np.int64)
    for j in range(S):
        for r, i in enumerate(record):
            slot[j, i] = j * len(record) + r
    steps = max(setup.sim.steps_of(h) for h in packed.horizon)
    stride = setup.sim.record_stride_of(steps)  # = sim.record_stride for a fixed horizon
    rows = steps // stride + 2
    params = setup.params()
    params[0]["sim"]["record_stride"] = stride
    rec = np.zeros((max(1, S * len(record)), rows if record else 0), dtype=record_dtype(setup.vehicle.n))
    out = np.zeros((S, N), dtype=FLIGHT_DTYPE)
    b = np.broadcast_to(np.inf if bound is None else np.asarray(bound, dtype=np.float64), (S, N)).copy()
    if np.any(np.isnan(b)):
        raise ValueError("bound must not be NaN (inf = no pruning)")
    args = (g, params, packed.obstacles, packed.n_obstacles, packed.start, packed.target, packed.init, packed.dist,
            packed.horizon, b, slot, rec, out)
    if kernel == "lanes" and lanes_fly(setup.vehicle.n):
        with compiling(fly_lanes):  # a notice when the kernels must be compiled; the cache sealed after
            fly_lanes(*args, shares_for(S * N))
    else:
        with compiling(fly_batch):
            fly_batch(*args)
    flights = {name: out[name].copy() for name in BatchResult.FIELDS if name != "horizon"}
    res = BatchResult(**flights, horizon=np.repeat(packed.horizon[:, None], N, axis=1))
    for j in range(S):
        for i in record:
            tr = _trajectory(rec[slot[j, i], : int(out["n_rec"][j, i])], setup.vehicle, packed.scenarios[j])
            res.trajectories[i if single else (j, i)] = tr
    if single:
        for name in BatchResult.FIELDS:
            setattr(res, name, getattr(res, name)[0])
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
