# What the leader's speed limit does to J: `python -m pso_payload.study leader_limits`
# (= `python pipelines/leader_limits.py`). DE on `paper` (50 x 40 = 2,000 evaluations per seed) with the
# default settings but no swing limit (sim.swing_limit=3.14), at every planner.v_max of `speeds`; and the
# planner's evaluation point (planner.feedback: vehicle, leader) at the default limits, into
# <sweep_dir>_feedback. The report: per speed the best J, the speed floor and its share, swing, clearance.
description: the leader's speed limit against the speed floor of J; the planner's evaluation point
speeds: [2, 2.5, 3, 4, 5]  # leader speed limits [m/s] (the 60 s horizon needs >= 1.5)
seeds: 2
launcher: joblib
workers: 2
record: false
overrides: []
sweep_dir: multirun/leader_limits
out: reports/leader_limits
sweeps:
  - name: limits
    dir: ${sweep_dir}
    overrides: [sim.swing_limit=3.14]
    grid:
      variant: de
      layout: paper
      planner.v_max: ${speeds}
      seed: ${study.range:${seeds}}
      budget.particles: 50
      budget.iterations: 40
  - name: feedback
    dir: ${sweep_dir}_feedback
    grid:
      variant: de
      layout: paper
      planner.feedback: [leader, vehicle]
      seed: ${study.range:${seeds}}
      budget.particles: 50
      budget.iterations: 40
report:
  module: pso_payload.report.leader_limits
  args: ["{sweep:limits}"]
  options: {--feedback: "{sweep:feedback}", --out: "${out}", --command: "{command}"}
