# Reference optima, the best known J per layout: `python -m pso_payload.study reference`
# (= `python pipelines/reference.py`). Two long searches per layout with the default settings, seed 0,
# `factor` x the paper's 5,000 evaluations each: DE (population 100) and CMA-ES (BIPOP restarts,
# popsize 50); the best of either (or of a job under `also` with the default settings) per layout is
# <out>/best_known.json, which the paper and budget reports read.
description: DE and CMA-ES at 20x the paper's budget per layout, the best known J
layouts: [paper, sparse, dense, static]
factor: 20  # budget in multiples of the paper's 5,000 evaluations
also: []  # further sweep directories whose jobs with the default settings count too
launcher: joblib
workers: 2
record: false
overrides: []
sweep_dir: multirun/reference
out: reports/reference
sweeps:
  - name: de
    dir: ${sweep_dir}/de
    grid:
      variant: de
      layout: ${layouts}
      seed: 0
      budget.particles: 100
      budget.evaluations: ${study.times:${factor},5000}
  - name: cmaes
    dir: ${sweep_dir}/cmaes
    overrides: [variant.restarts=9, variant.restart_mode=bipop]
    grid:
      variant: cmaes
      layout: ${layouts}
      seed: 0
      budget.particles: 50
      budget.evaluations: ${study.times:${factor},5000}
report:
  module: pso_payload.report.reference
  args: ["{inputs}"]
  options: {--layouts: "${layouts}", --factor: "${factor}", --out: "${out}", --command: "{command}",
            --minutes: "{sweep_minutes}"}
  repeated: {--also: "${also}"}
