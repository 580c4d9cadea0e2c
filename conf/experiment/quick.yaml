# @package _global_
# Smoke-test budget: 6 particles x 3 iterations at dt 0.01 s (about a second of compute a job). The
# horizon is the default, the scenario's (sim.horizon_mode=scenario: 2 x the straight-line time at the
# leader's limits + 10 s, 62.3 s on `paper`): a shorter one ends flights before the payload can settle.
budget:
  particles: 6
  iterations: 3
sim:
  dt: 0.01
