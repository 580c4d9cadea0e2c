# The paper's experiment, enlarged: `python -m pso_payload.study paper` (= `python pipelines/paper.py`).
# experiment=paper (§IV: 50 particles x 100 iterations), every variant, two sweeps:
#   paper:  layout `paper`, seeds 0 .. seeds-1, into <sweep_dir>/paper;
#   others: the other layouts, seeds 0 .. other_seeds-1, into <sweep_dir>/others;
# then `python -m pso_payload.report <the sweeps> --out <out>` (J* from reports/reference/best_known.json
# when it exists). The sweep directories are absolute, so workers on other machines (launcher=ray_cluster)
# write to the same place.
description: the paper's experiment on four layouts, then Figures 3-6, tables and statistics
experiment: paper
variants: [classic, tviw, sapso, de, cmaes, lhs]  # the paper's three, then the baselines DE, CMA-ES, LHS
layouts: [paper, sparse, dense, static]
seeds: 20  # on the paper layout
other_seeds: 10  # on every other layout
launcher: joblib
workers: 2
record: true
overrides: []  # e.g. [hydra.launcher.ray.remote.num_cpus=2] (pipelines/paper.py --override)
sweep_dir: multirun/paper
out: reports/paper
sweeps:
  - name: paper
    dir: ${sweep_dir}/paper
    overrides: ["experiment=${experiment}"]
    grid:
      variant: ${variants}
      layout: ${study.only:${layouts},paper}
      seed: ${study.range:${seeds}}
  - name: others
    dir: ${sweep_dir}/others
    overrides: ["experiment=${experiment}"]
    grid:
      variant: ${variants}
      layout: ${study.without:${layouts},paper}
      seed: ${study.range:${other_seeds}}
report:
  module: pso_payload.report
  args: ["{inputs}"]
  options: {--out: "${out}"}
