# Robust tuning (sim/scenario_draws.py, sim/fitness.py): every evaluation flies the same K = 8 training
# scenarios drawn from the layout's family with the job seed (obstacle fields, moving-obstacle
# speeds and headings, gusts when on, initial-state noise), objective = CVaR at alpha = 0.75 (the
# mean of the 2 worst of 8). The held-out evaluation draws M = 100 other scenarios.
distribution: family
train: 8
aggregate: cvar
alpha: 0.75
position_noise: 0.3  # [m]
attitude_noise: 0.05  # [rad]
swing_noise: 0.1  # [rad]
held_out: 100
