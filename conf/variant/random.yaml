# Uniform random search baseline (not in the paper): budget.iterations batches of budget.particles points
# drawn uniformly in the gain box from the job's seeded Generator. No settings.
name: random
