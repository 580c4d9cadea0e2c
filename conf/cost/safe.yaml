# Safety-aware cost (the default; sim/cost.py): J_safe = J + weight * int b(clearance) dt, with the
# barrier b = ((margin + band - c) / band)^2 for margin <= c < margin + band (margin =
# sim.collision_margin). One second spent at the margin costs `weight` in J's unit (m s^2).
kind: safe
band: 1.0  # [m]
weight: 1000.0  # [m s]
