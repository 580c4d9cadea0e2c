"""A scenario: one mission a flight flies (payload start and target, obstacles, initial state, gusts seed).

Frame: x, y horizontal, z DOWN, ground z = 0. The payload starts at rest on the ground at
``start`` with the quadrotor ``cable_length`` (0.75 m = 3 x 0.25 m links) above it, i.e. at
start - 0.75 e3. Named and random obstacle layouts are built in layouts.py; scenarios drawn from
a layout family (training and held-out draws, initial-state noise) in scenario_draws.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .obstacles import Obstacles, distances

E3 = np.array([0.0, 0.0, 1.0])


def check_region(region, owner: str) -> tuple:
    """A draw region ((x_lo, x_hi), (y_lo, y_hi)) [m] as a tuple, else ValueError naming ``owner``."""
    r = np.asarray(region, dtype=np.float64)
    if r.shape != (2, 2) or not np.all(np.isfinite(r)) or not np.all(r[:, 0] < r[:, 1]):
        raise ValueError(f"{owner}.region must be ((x_lo, x_hi), (y_lo, y_hi)) finite with lo < hi, got {region}")
    return tuple(map(tuple, r.tolist()))


def check_point(p, owner: str) -> np.ndarray:
    """A finite (3,) position [m] as a read-only array, else ValueError naming ``owner``."""
    a = np.array(p, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{owner} must be a finite (3,) position [m], got {p}")
    a.setflags(write=False)
    return a


def key_points(start: np.ndarray, target: np.ndarray, cable_length: float) -> dict:
    """Points that must stay clear: payload and quadrotor (cable_length above) at start/target."""
    return {"payload start": start, "quadrotor start": start - cable_length * E3,
            "payload target": target, "quadrotor target": target - cable_length * E3}


@dataclass(frozen=True)
class Scenario:
    """A mission: payload start and target [m], obstacles, draw region, seed used.

    Every obstacle's surface must be more than ``margin`` [m] from the payload and the quadrotor
    (``cable_length`` above the payload) at the start and at the target, at t = 0.
    """

    name: str
    start: np.ndarray
    target: np.ndarray
    obstacles: Obstacles
    region: tuple = ((5.0, 42.0), (5.0, 56.0))
    seed: int | None = None
    margin: float = 2.0
    cable_length: float = 0.75
    initial_state: np.ndarray | None = None  # plant state at t = 0 (plant.slices); None = hanging at rest
    disturbance_seed: int | None = None  # gusts of this scenario; None = sim.disturbance_seed

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", check_point(self.start, "Scenario.start"))
        object.__setattr__(self, "target", check_point(self.target, "Scenario.target"))
        object.__setattr__(self, "region", check_region(self.region, "Scenario"))
        if not isinstance(self.obstacles, Obstacles):
            raise ValueError(f"Scenario.obstacles must be an Obstacles, got {type(self.obstacles).__name__}")
        if not (np.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"Scenario.margin must be a finite value >= 0 [m], got {self.margin}")
        if not (np.isfinite(self.cable_length) and self.cable_length >= 0):
            raise ValueError(f"Scenario.cable_length must be a finite value >= 0 [m], got {self.cable_length}")
        if self.initial_state is not None:
            s = np.array(self.initial_state, dtype=np.float64)
            if s.ndim != 1 or (s.size - 18) % 6 or s.size < 24 or not np.all(np.isfinite(s)):
                raise ValueError(f"Scenario.initial_state must be a finite plant state of size 18 + 6n, got shape {s.shape}")
            s.setflags(write=False)
            object.__setattr__(self, "initial_state", s)
        pts = key_points(self.start, self.target, self.cable_length)
        d = distances(self.obstacles, 0.0, np.array(list(pts.values())))  # (4, K)
        for i, (label, p) in enumerate(pts.items()):
            bad = np.flatnonzero(d[i] <= self.margin)
            if bad.size:
                k = int(bad[np.argmin(d[i, bad])])
                raise ValueError(f"Scenario {self.name!r}: obstacle {k} is {d[i, k]:.3f} m from the {label} "
                                 f"{p.tolist()} at t = 0 (must be > margin = {self.margin} m)")

    @property
    def quad_start(self) -> np.ndarray:
        """Quadrotor start position [m] (cable_length above the payload, z down)."""
        return self.start - self.cable_length * E3
