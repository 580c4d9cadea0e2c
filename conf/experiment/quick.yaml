# @package _global_
# Smoke-test budget: 6 particles x 3 iterations at dt 0.01 s (about a second of compute a job).
# The horizon stays 60 s: the leader is speed-limited (3 m/s, 3.36 m/s^2) and the target is 76 m
# away, so a shorter horizon ends flights before the payload can settle.
budget:
  particles: 6
  iterations: 3
sim:
  dt: 0.01
  horizon: 60.0
