# Budget, paper §IV: 50 particles x 100 iterations = 5,000 closed-loop flights per job
# (other fields: pso.PSOConfig defaults).
particles: 50
iterations: 100
v_max_fraction: 0.2  # velocity clamp = fraction of each gain's range
boundary: clip  # clip | reflect | random
nan_policy: worst  # worst (non-finite fitness = +inf, counted) | raise
