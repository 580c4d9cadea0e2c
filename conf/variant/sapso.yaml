# Self-adaptive PSO (eqs 22-23), paper §IV: w in [0.5, 0.9]; c1 + c2 = alpha.
name: sapso
w_min: 0.5
w_max: 0.9
alpha: 4.0
v_max_fraction: 0.2  # velocity clamp = fraction of each gain's range
boundary: clip  # clip | reflect | random
