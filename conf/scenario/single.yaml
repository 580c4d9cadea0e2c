# One scenario per evaluation: the named layout itself (layout.seed), no noise (sim/scenario_draws.py).
# The paper's setting and the default of experiment=paper.
distribution: fixed
train: 1
