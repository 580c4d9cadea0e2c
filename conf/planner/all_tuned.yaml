# Issue 20: every planner option on (whole-body field, CBF filter, ZV shaper), the CBF's rate and margin tuned
# beside the six gains (as planner=cbf_tuned).
whole_body: true
cbf: true
cbf_gamma: 1.0
cbf_margin: 0.8
shaper: zv
tune: [cbf_gamma, cbf_margin]
cbf_gamma_bounds: [0.05, 50.0]  # [1/s]
cbf_margin_bounds: [0.01, 2.0]  # [m]
