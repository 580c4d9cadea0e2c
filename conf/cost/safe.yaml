# Safety-aware cost (the default until issue 19, now cost=delivery; sim/cost.py): J_safe = J + weight * int [b(u_c) + b(u_s)] dt with the
# barrier b(u) = (1 - u)^2 / u on u_c = (clearance - sim.collision_margin) / band and
# u_s = (sim.swing_limit - swing) / swing_band: 0 outside the bands, +inf at the limits.
kind: safe
band: 1.0  # [m]
swing_band: 0.2  # [rad]
weight: 300.0  # [m s]
