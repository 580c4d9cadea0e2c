# Planners beyond the paper (issue 20): `python -m pso_payload.study planners` (= `python pipelines/planners.py`).
# An ablation of the leader: the paper's (planner=paper), each option alone (whole_body, cbf, zv) and all
# together, tuned robustly (scenario=robust, K = `train` training draws, CVaR) on each family and flown on
# `scenarios` held-out scenarios per job (python -m pso_payload.evaluate); then
# `python -m pso_payload.report.planners <sweep> --out <out>`. Every planner tunes the paper's six gains
# (the planner's own parameters fixed from its preset, conf/planner/); cbf_tuned tunes the CBF's gamma and
# margin beside them (planner.tune, docs/model.md §16.5: 8 dimensions, the same budget; all_tuned likewise with
# every option on). Planners of one family and seed fly the same held-out scenarios, so they are compared
# scenario by scenario (McNemar).
# Default budget kept modest: 6 planners x 3 families x 2 seeds = 36 jobs of 20 x 20 x K = 8 = 115,200 tuning
# flights + 36 x 100 held-out scenarios x 3 gain vectors x 2 (10 ms and 1 ms). Bigger:
# `--set particles=50 --set iterations=100 --set seeds=10`.
description: the paper's leader against whole-body clearance, a CBF filter and a ZV shaper, held-out
experiment: paper
variants: [classic]
planners: [paper, whole_body, cbf, zv, all, cbf_tuned]
layouts: [paper, static, dense]
seeds: 2
train: 8  # K training scenarios per evaluation
particles: 20
iterations: 20
scenarios: 100  # M held-out scenarios per job
launcher: joblib
workers: 2
record: false
overrides: []
sweep_dir: multirun/planners
out: reports/planners
sweeps:
  - name: planners
    dir: ${sweep_dir}
    overrides: ["experiment=${experiment}", scenario=robust]
    grid:
      variant: ${variants}
      planner: ${planners}
      layout: ${layouts}
      seed: ${study.range:${seeds}}
      scenario.train: ${train}
      budget.particles: ${particles}
      budget.iterations: ${iterations}
evaluate:
  scenarios: ${scenarios}
  force: false
report:
  module: pso_payload.report.planners
  args: ["${sweep_dir}"]
  options: {--out: "${out}"}
