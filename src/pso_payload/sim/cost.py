"""The cost the optimisers minimise (conf group ``cost``): the paper's J alone, or J plus safety terms.

``time`` (eq 24 as printed): J = int_0^T t |e| dt [m s^2], e = target - payload position.

``safe``: J_safe = J + W int_0^T [b(u_c) + b(u_s)] dt with b(u) = (1 - u)^2 / u for 0 < u < 1 and 0
for u >= 1 (steps.barrier), on two hard limits:

* clearance: u_c = (c - m) / band, c the vehicle's clearance now (quadrotor sphere, every cable
  segment, payload sphere; obstacles only), m = ``sim.collision_margin``;
* swing: u_s = (limit - swing) / swing_band, limit = ``sim.swing_limit``.

b is dimensionless, 0 outside the band and +inf at the limit, so a flight costs more the closer it
comes to a collision or to the swing limit: optima cannot sit on those cliffs, where J jumps by a
failure penalty and a change of step size can move a flight across (docs/model.md §8). W [m s]
converts it to J's unit: one second at u = 0.5 (b = 0.5) costs W / 2 m s^2.

``delivery`` (the default; docs/model.md §14): delivery first.

  J_del = J + W int_0^T b(u_c) dt + W_s b(u_s,peak) [+ P_timeout if not delivered at T],

* the clearance barrier of ``safe``, integrated, weight W;
* the swing term on the **peak** swing: u_s,peak = (limit - max_{t' <= t} swing) / swing_band, weight
  W_s = ``swing_weight`` [m s^2]; the running maximum only grows, so this term (and the running
  J) never decreases along a flight and pruning against a bound stays exact;
* a flight that has not delivered (final payload error e_T > ``sim.settle_radius``) at the end of
  its horizon T is a failure (status ``timeout``, counted apart from the other failures) with
  P_timeout = sim.penalty_scale x (|e0| + e_T) T^2 / 2: the do-nothing cost D = penalty_scale x
  |e0| T^2 / 2, plus the remaining error held over the whole horizon, continuous and increasing in
  e_T. So J_del(timeout) > D, and a flight left short never beats an arriving flight whose J_del
  is below D (penalty_scale > 0);
* a flight that ends early by a failure at t_f with error e_f keeps eq 25's penalty (e_f held for the
  rest of T, + D) and adds the timeout penalty of that held error, ps e_f T^2 / 2: it costs what the
  same flight would cost had it hovered safely at e_f until T and timed out (exactly so for ``stuck``,
  a leader that cannot progress, which is a safe failure), so no failure is cheaper than that timeout.
  A safety failure (collision, swing, diverged) adds ``safety_penalty`` x D more, so it costs more
  than the safe flight with the same error history (docs/model.md §14).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .records import I8, KernelRecord, choice_code, kernel_field

COST_KINDS = ("time", "safe", "delivery")
TIME, SAFE, DELIVERY = range(3)  # the kernel's codes (cost.kind)


@dataclass(frozen=True)
class CostConfig(KernelRecord):
    """kind: time (the paper's J), safe (J + W int barriers dt) or delivery (J + W int b_clearance dt + W_s
    b(peak swing) + timeout penalty, also on an early failure's held error, + safety_penalty x D on a safety
    failure); band [m], swing_band [rad], weight W [m s], swing_weight W_s [m s^2], safety_penalty [D]."""

    kind: str = kernel_field("delivery", I8, convert=choice_code(COST_KINDS))  # paper_literal: time; record: the index
    band: float = kernel_field(1.0)  # the clearance barrier acts between the margin and margin + band [m]
    swing_band: float = kernel_field(0.2)  # the swing barrier acts within this of sim.swing_limit [rad]
    weight: float = kernel_field(300.0)  # W: J per second of barrier value 1 [m s]
    swing_weight: float = kernel_field(1000.0)  # W_s (delivery): J at peak-swing barrier value 1 [m s^2]
    safety_penalty: float = kernel_field(1.0)  # (delivery) extra do-nothing costs D of a collision, swing, divergence

    def __post_init__(self) -> None:
        if self.kind not in COST_KINDS:
            raise ValueError(f"cost.kind must be one of {COST_KINDS}, got {self.kind!r}")
        if isinstance(self.band, bool) or not isinstance(self.band, (int, float)) or not (
                math.isfinite(self.band) and self.band > 0):
            raise ValueError(f"cost.band must be a finite number > 0 [m], got {self.band!r}")
        if isinstance(self.swing_band, bool) or not isinstance(self.swing_band, (int, float)) or not (
                math.isfinite(self.swing_band) and 0 < self.swing_band <= math.pi):
            raise ValueError(f"cost.swing_band must be a number in (0, pi] [rad], got {self.swing_band!r}")
        for name, unit in (("weight", "m s"), ("swing_weight", "m s^2"), ("safety_penalty", "do-nothing costs")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
                raise ValueError(f"cost.{name} must be a finite number >= 0 [{unit}], got {v!r}")
