# Uniform random search baseline (not in the paper): pso.iterations batches of pso.particles points
# drawn uniformly in the gain box from the job's seeded Generator. No settings.
name: random
