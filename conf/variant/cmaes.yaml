# CMA-ES baseline (pycma ask/tell, not in the paper); popsize = budget.particles, one generation per
# fitness call; searches the unit cube with pycma's BoundTransform (docs/model.md §7).
name: cmaes
sigma0: 0.25  # initial step size as a fraction of each gain's range (pycma: about 1/4 of the domain)
x0: 0.5  # initial mean: relative position in each gain's range (0.5 = centre of [0.001, 1])
restarts: 0  # restarts within the budget when pycma's termination criteria stop a run (0 = none: stop early)
restart_mode: ipop  # ipop (popsize doubles per restart) | bipop (alternates large and small populations)
