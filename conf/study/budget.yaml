# The budget study (issue 10): `python -m pso_payload.study budget` (= `python pipelines/budget.py`).
# Every optimiser at `budgets` evaluations (multiples of `particles`) on `layouts`, seeds 0 .. seeds-1,
# with the `experiment` settings and no recording (split: budget):
#   <sweep_dir>/prefix:  the variants whose run does not depend on the total budget (classic, SAPSO, DE,
#                        CMA-ES, random search) once, at the largest budget; the report reads the smaller
#                        budgets off their convergence history (bitwise the shorter runs, tests/optim/test_prefix.py);
#   <sweep_dir>/budgets: PSO-TVIW and LHS at every budget;
#   <sweep_dir>/ngopt:   NGOpt where its choice runs with the installed nevergrad/numpy;
# then `python -m pso_payload.report.budget <the sweeps> [reused jobs] --out <out> --budgets <report_budgets>`.
# `--reuse DIR` reads jobs of identical config hash from DIR instead of running them.
description: every optimiser at 500 to 20,000 evaluations on paper and static
experiment: paper
variants: [classic, tviw, sapso, de, cmaes, random, lhs, ngopt]
# static: the multimodal layout whose tuned flights settle; on dense none settles within the 60 s horizon
# and J's numerical error is ~19 % (reports/paper)
layouts: [paper, static]
seeds: 10
particles: 50  # batch size (budget.particles); budgets are multiples of it
budgets: [500, 1000, 2000, 5000, 10000, 20000]  # evaluations
report_budgets: ${budgets}  # budgets the report reads; the prefix variants give every one up to the largest run
paper_budget: 5000  # the README picks an optimiser at this and 4x it
best_known: null  # JSON file {layout: best known J} for the success criterion (null: the best J of the study)
launcher: joblib
workers: 2
record: false
overrides: []
sweep_dir: multirun/budget
out: reports/budget
sweeps:
  - name: budget
    dir: ${sweep_dir}
    split: budget
    overrides: ["experiment=${experiment}"]
    grid:
      variant: ${variants}
      layout: ${layouts}
      seed: ${study.range:${seeds}}
      budget.particles: ${particles}
      budget.evaluations: ${budgets}
report:
  module: pso_payload.report.budget
  args: ["{inputs}"]
  options: {--out: "${out}", --budgets: "${report_budgets}", --paper-budget: "${paper_budget}",
            --best-known: "${best_known}"}
