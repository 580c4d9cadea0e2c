# PSO with time-varying inertia weight, paper §IV: w in [0.5, 0.9], c1 = c2 = 2.
# tviw_schedule: decreasing (w_max -> w_min, the usual TVIW) or printed (the paper's equation
# as printed, which rises w_min -> w_max); see docs/_pso.md.
name: tviw
w_min: 0.5
w_max: 0.9
c1: 2.0
c2: 2.0
tviw_schedule: decreasing
v_max_fraction: 0.2  # velocity clamp = fraction of each gain's range
boundary: clip  # clip | reflect | random
