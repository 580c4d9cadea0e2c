# Issue 20 item 2: the CBF filter with its rate and margin tuned beside the six gains (gain vector of 8:
# k_mx .. k_tz, cbf_gamma, cbf_margin; sim/tuned.py). Searched in the boxes below, in optim.space (log10 by
# default); the preset's cbf_gamma / cbf_margin are what the held-out references (hand-set, SAPSO gains) fly.
cbf: true
cbf_gamma: 1.0
cbf_margin: 0.8
tune: [cbf_gamma, cbf_margin]
cbf_gamma_bounds: [0.05, 50.0]  # [1/s]; 50 = 1 / sim.DT_MAX (1 - gamma dt >= 0)
cbf_margin_bounds: [0.01, 2.0]  # [m]; 0.01 not 0: log10-searchable
