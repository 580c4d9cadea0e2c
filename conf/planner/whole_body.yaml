# Issue 20 option 1: the repulsion from the most critical of quadrotor, cable and payload (sim/whole_body.py).
whole_body: true
