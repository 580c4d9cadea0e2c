# Latin-hypercube baseline (not in the paper): one scrambled scipy.stats.qmc.LatinHypercube design of
# pso.particles x pso.iterations points, evaluated pso.particles rows per call. No settings.
name: lhs
