# Robust against per-scenario tuning, held-out (issue 9): `python -m pso_payload.study generalise`
# (= `python pipelines/generalise.py`). One sweep: variants x layout families x seeds x K training
# scenarios, all with scenario=robust (K = 1 is scenario.train=1, not scenario=single: then K is the
# only difference, pipelines/README.md), no recording; then `python -m pso_payload.evaluate` on every
# complete job with `scenarios` held-out scenarios (heldout.rrd for one job per family: the largest K,
# the first variant, the lowest seed) and `python -m pso_payload.report.generalise <sweep> --out <out>`.
# The tuning seed is the unit of the report's tests (issue 25.5): 10 seeds per cell, the fewest whose exact
# Wilcoxon test (smallest p 2/2^10 = 0.00195) can pass Holm's first step over a family's 6 tests (0.05/6).
# Cost (`--dry-run`): 40 jobs, 20 x 5,000 (K = 1) + 20 x 5,000 x 8 (K = 8) = 900,000 tuning flights, 12,000
# held-out flights, ~2,200 flight-equivalents of re-flights: ~914,000 flights, 0.61x the paper study's 1.5 M;
# at the last run's rate (549,000 flights in 25.1 min, 2 workers) about 42 min. The 1 ms re-flight of the
# held-out flights (status_fine_step) adds up to 10x their 12,000 if the evaluation re-flies all of them.
# CMA-ES as a second tuner (`--set variants=[classic,cmaes]`) doubles it (~84 min); classic PSO is the paper's.
description: tuned on K = 1 or K = 8 scenarios, every job flown on held-out scenarios
experiment: paper  # the budget (50 x 100) and settings of the jobs
variants: [classic]
planner: null  # null: the experiment's leader (the paper's IAPF); all: issue 20's leader (reports/generalise_all)
layouts: [paper, static]
seeds: 10  # tuning seeds per (variant, family, K): the unit of the tests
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
      planner: ${planner}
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
