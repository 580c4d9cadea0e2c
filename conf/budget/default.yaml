# Budget of every optimiser (optim.base.Budget), paper §IV: 50 particles x 100 iterations = 5,000
# closed-loop flights per job; `particles` is the batch size of one fitness call (the swarm, DE's
# population, CMA-ES's popsize, NGOpt's workers). The swarm mechanics are variant.* keys.
particles: 50
iterations: 100
nan_policy: worst  # worst (non-finite fitness = +inf, counted) | raise
pruning: true  # stop a flight once its running J exceeds what its optimiser could use (exact: docs/model.md §12)
