# Issue 20 option 2: the CBF safety filter on the leader's velocity (sim/cbf.py); gamma [1/s], margin [m].
cbf: true
cbf_gamma: 1.0
cbf_margin: 0.8
