# @package _global_
# The paper's experiment (§IV) as a sweep: `python -m pso_payload.run experiment=paper`
# (multirun by default). Command-line values win over these, e.g. `experiment=paper seed=0`.
# Rerunning resumes into the same directory.
budget:
  particles: 50
  iterations: 100
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/paper
  sweeper:
    params:
      variant: classic,tviw,sapso,de,cmaes,lhs  # the paper's three, then baselines not in the paper
      seed: 0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19  # 20 seeds: power (docs/model.md)
      layout: paper
