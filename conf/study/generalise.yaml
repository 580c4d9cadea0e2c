# Robust against per-scenario tuning, held-out (issue 9): `python -m pso_payload.study generalise`
# (= `python pipelines/generalise.py`). One sweep: variants x layout families x seeds x K training
# scenarios, all with scenario=robust (K = 1 is scenario.train=1, not scenario=single: then K is the
# only difference, pipelines/README.md), no recording; then `python -m pso_payload.evaluate` on every
# complete job with `scenarios` held-out scenarios (heldout.rrd for one job per family: the largest K,
# the first variant, the lowest seed) and `python -m pso_payload.report.generalise <sweep> --out <out>`.
description: tuned on K = 1 or K = 8 scenarios, every job flown on held-out scenarios
experiment: paper  # the budget (50 x 100) and settings of the jobs
variants: [classic, cmaes]
layouts: [paper, static]
seeds: 3
train: [1, 8]  # K
particles: null  # null: the experiment's budget.particles
iterations: null  # null: the experiment's budget.iterations
scenarios: 100  # M held-out scenarios per job
launcher: joblib
workers: 2
record: false
overrides: []
sweep_dir: multirun/generalise
out: reports/generalise
sweeps:
  - name: generalise
    dir: ${sweep_dir}
    overrides: ["experiment=${experiment}", scenario=robust]
    grid:
      variant: ${variants}
      layout: ${layouts}
      seed: ${study.range:${seeds}}
      scenario.train: ${train}
      budget.particles: ${particles}
      budget.iterations: ${iterations}
evaluate:
  scenarios: ${scenarios}
  force: false  # re-evaluate jobs whose evaluation already matches
report:
  module: pso_payload.report.generalise
  args: ["${sweep_dir}"]
  options: {--out: "${out}"}
