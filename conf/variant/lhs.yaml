# Latin-hypercube baseline (not in the paper): one scrambled scipy.stats.qmc.LatinHypercube design of
# budget.particles x budget.iterations points, evaluated budget.particles rows per call. No settings.
name: lhs
