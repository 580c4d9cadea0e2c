# The gains printed in §IV read as SI torque gains (= closed_loop.paper_printed_control()).
position:
  lam: [0.04, 0.04, 0.8]
  k_switch: [0.06, 0.06, 0.08]
  phi: [0.01, 0.01, 0.01]
  max_tilt: 0.6
attitude:
  kp: [0.05, 0.05, 0.08]  # [N m / rad]
  kd: [0.6, 0.6, 0.8]
  ki: [0.15, 0.15, 0.1]
  scaling: torque
  integral_limit: 0.5
