# Classic PSO (eqs 20-21), paper §IV: w = 0.6, c1 = c2 = 2.
name: classic
w: 0.6
c1: 2.0
c2: 2.0
v_max_fraction: 0.2  # velocity clamp = fraction of each gain's range
boundary: clip  # clip | reflect | random
