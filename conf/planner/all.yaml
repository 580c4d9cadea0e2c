# Issue 20: every planner option on (whole-body field, CBF filter, ZV shaper).
whole_body: true
cbf: true
cbf_gamma: 1.0
cbf_margin: 0.8
shaper: zv
