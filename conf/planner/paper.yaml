# The paper's IAPF leader, explicitly (issue 20): every planner option beyond the paper off. The same
# leader as planner=default (bitwise: tests/sim/test_planners.py); the ablation's reference planner.
whole_body: false
cbf: false
shaper: none
