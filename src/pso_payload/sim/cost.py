"""The cost the optimisers minimise (conf group ``cost``): the paper's J alone, or J plus a clearance barrier.

``time`` (eq 24 as printed): J = int_0^T t |e| dt [m s^2], e = target - payload position.

``safe``: J_safe = J + W int_0^T b(c(t)) dt, with c(t) the vehicle's clearance now (quadrotor
sphere, every cable segment, payload sphere; obstacles only), m = ``sim.collision_margin`` and the
barrier b(c) = ((m + band - c) / band)^2 for m <= c < m + band, 0 beyond (c < m is a collision).
b is dimensionless in [0, 1]; W [m s] is what one second spent at the margin costs in J's unit
(m s^2 per s). So the repulsion gains trade clearance against time instead of riding the margin.
See docs/model.md (safety) for the values and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

COST_KINDS = ("time", "safe")


@dataclass(frozen=True)
class CostConfig:
    """kind: time (the paper's J) or safe (J + weight x int barrier dt); band [m], weight [m s]."""

    kind: str = "safe"  # paper_literal: time
    band: float = 1.0  # the barrier acts between the margin and margin + band [m]
    weight: float = 1000.0  # J added per second spent at the margin [m s]

    def __post_init__(self) -> None:
        if self.kind not in COST_KINDS:
            raise ValueError(f"cost.kind must be one of {COST_KINDS}, got {self.kind!r}")
        if isinstance(self.band, bool) or not isinstance(self.band, (int, float)) or not (
                math.isfinite(self.band) and self.band > 0):
            raise ValueError(f"cost.band must be a finite number > 0 [m], got {self.band!r}")
        if isinstance(self.weight, bool) or not isinstance(self.weight, (int, float)) or not (
                math.isfinite(self.weight) and self.weight >= 0):
            raise ValueError(f"cost.weight must be a finite number >= 0 [m s], got {self.weight!r}")

    def record(self):
        """The named record the numba kernels read (records.COST_DTYPE)."""
        from .records import cost_record

        return cost_record(self)
