"""Linearised closed loop at hover: eigenvalues of the sampled-data step map.

The step map is exactly what the simulator runs (``control.control_step`` then
``plant.rk4_step``) with the leader held at a fixed point, so the eigenvalues say whether the
controller presets stabilise this plant at this dt. Extended state: [plant state, PID integrators].
Directions off the manifold (|q_i| = 1, R in SO(3)) are removed by the projection and show up as
eigenvalues near 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .control import ControlParams, control_step
from .plant import VehicleParams, hanging_state, plant_work, rk4_step, state_size
from .sim_config import SimConfig


@dataclass
class HoverLinearisation:
    eigenvalues: np.ndarray  # of the discrete step map
    dt: float

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(self.eigenvalues)))

    @property
    def continuous(self) -> np.ndarray:
        """Equivalent continuous-time eigenvalues log(lambda) / dt [1/s] (non-zero lambdas)."""
        lam = self.eigenvalues[np.abs(self.eigenvalues) > 1e-6]
        return np.log(lam.astype(complex)) / self.dt

    @property
    def slowest_decay(self) -> float:
        """Largest real part of the continuous eigenvalues [1/s] (< 0: asymptotically stable)."""
        return float(np.max(self.continuous.real))


def step_map(x: np.ndarray, vehicle: VehicleParams, control: ControlParams, dt: float, ref: np.ndarray) -> np.ndarray:
    """One closed-loop sample from x = [state, integrators], leader fixed at ``ref`` (payload point)."""
    n = vehicle.n
    m = state_size(n)
    s = np.array(x[:m], dtype=np.float64)
    integ = np.array(x[m:], dtype=np.float64)
    veh = vehicle.record()
    f, tx, ty, tz, _, _ = control_step(s, ref[0], ref[1], ref[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                       control.position.record(), control.attitude.record(), veh, integ, dt)
    rk4_step(s, f, tx, ty, tz, 0.0, 0.0, 0.0, veh, dt, plant_work(n))
    return np.concatenate([s, integ])


def linearise_hover(vehicle: VehicleParams | None = None, control: ControlParams | None = None,
                    sim: SimConfig | None = None, eps: float = 1e-6) -> HoverLinearisation:
    """Central-difference Jacobian of :func:`step_map` at hover and its eigenvalues."""
    vehicle = vehicle or VehicleParams()
    control = control or ControlParams()
    dt = (sim or SimConfig()).dt
    ref = np.array([0.0, 0.0, 0.0])
    x0 = np.concatenate([hanging_state(vehicle, ref - np.array([0, 0, vehicle.cable_length])), np.zeros(3)])
    f0 = step_map(x0, vehicle, control, dt, ref)
    if not np.allclose(f0, x0, atol=1e-9):
        raise RuntimeError("hover is not an equilibrium of the step map")
    A = np.empty((x0.size, x0.size))
    for j in range(x0.size):
        d = np.zeros_like(x0)
        d[j] = eps
        A[:, j] = (step_map(x0 + d, vehicle, control, dt, ref) - step_map(x0 - d, vehicle, control, dt, ref)) / (2 * eps)
    return HoverLinearisation(eigenvalues=np.linalg.eigvals(A), dt=dt)
