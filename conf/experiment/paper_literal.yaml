# @package _global_
# The paper's experiment taken literally, as this project first rebuilt it (sim/presets.py:
# paper_literal): no collision margin, no swing limit, no ground, the paper's J alone, the leader at
# 2 m/s and 2 m/s^2 with the IAPF evaluated at the leader, early stop at 5 cm / 5 cm/s, a fixed 80 s horizon.
# `python -m pso_payload.run experiment=paper_literal` reproduces the previous reports/paper
# numbers (bitwise for the same gains: tests/sim/test_regression.py). Command-line values win.
defaults:
  - override /cost: time
sim:
  horizon_mode: fixed
  horizon: 80.0
  collision_margin: 0.0
  swing_limit: .inf
  ground: false
  stop_radius: 0.05
  stop_speed: 0.05
optim:  # the gains themselves on the paper's box (bitwise the runs before issue 19)
  space: linear
  lower: 0.001
  upper: 1.0
planner:
  v_max: 2.0
  a_max: 2.0
  feedback: leader
