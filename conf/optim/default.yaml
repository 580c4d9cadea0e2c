# The coordinates every optimiser searches (optim.space.SearchSpace, docs/model.md §13): the same
# transformed box and the same budget for the PSO variants, DE, CMA-ES, random, LHS and NGOpt.
# log: the optimiser moves log10(gain) on [log10 lower, log10 upper] (the gains span decades);
# linear: the gain itself on [lower, upper] (experiment=paper_literal: the paper's [0.001, 1]).
# Bounds in gain units: one number for all six gains or a list of six (k_mx, k_my, k_mz, k_tx, k_ty, k_tz).
# Everything a job writes (summary.json gains, the Parquet tables, the recording) is in gain units.
# Default box [1e-4, 10]: the attraction gains' optima (k_ty 2.2-9.4 on paper) lie inside it; the repulsion gains
# k_mx, k_my go to the lower bound, where the x-y repulsion is off (docs/model.md §13 says why that is acceptable).
space: log
lower: 0.0001
upper: 10.0
