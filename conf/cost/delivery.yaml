# Delivery-first cost (the default; sim/cost.py, docs/model.md §14):
#   J_del = J + weight * int b(u_c) dt + swing_weight * b(u_peak) [+ timeout penalty]
# with the barrier b(u) = (1 - u)^2 / u (0 for u >= 1) on u_c = (clearance - sim.collision_margin) / band,
# integrated over time as in cost=safe, and on the PEAK swing u_peak = (sim.swing_limit - max swing so
# far) / swing_band (non-decreasing along a flight: pruning stays exact). A flight not delivered
# (final error > sim.settle_radius) at the end of its horizon T is a failure (status timeout) costing
# sim.penalty_scale * (|e0| + e_T) * T^2 / 2 more: above the do-nothing cost, growing with e_T.
# A flight ended early by a failure (error e_f held for the rest of T, + the do-nothing cost D) adds
# that timeout penalty of e_f too (no failure is cheaper than the safe flight timing out at e_f), and a
# safety failure (collision, swing, diverged; not stuck) safety_penalty * D more.
kind: delivery
band: 1.0  # [m]
swing_band: 0.2  # [rad]
weight: 300.0  # [m s]
swing_weight: 1000.0  # [m s^2]
safety_penalty: 1.0  # extra do-nothing costs D of a collision, swing or divergence (>= 0)
