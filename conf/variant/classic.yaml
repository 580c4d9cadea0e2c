# Classic PSO (eqs 20-21), paper §IV: w = 0.6, c1 = c2 = 2.
name: classic
w: 0.6
c1: 2.0
c2: 2.0
