# Nevergrad NGOpt baseline (not in the paper; needs `pip install pso-payload[nevergrad]`): budget =
# budget.particles x budget.iterations, num_workers = budget.particles, batched ask/tell. NGOpt chooses its
# algorithm from the budget (D = 6, 50 particles: MetaModel below 5000 evaluations, which fails with
# nevergrad 1.0.12 on numpy >= 2.4; a CMA-ES portfolio from 5000 on). No settings.
name: ngopt
