# Sliding-mode position control and PID attitude control presets of the simulator
# (= closed_loop.ControlParams()). Attitude gains are inertia-scaled (tau = J U).
position:
  lam: [0.8, 0.8, 1.2]  # Lambda [1/s]
  k_switch: [1.5, 1.5, 3.0]  # K [m/s^2]
  phi: [1.0, 1.0, 1.0]  # boundary layer [m/s]
  max_tilt: 0.6  # [rad]
attitude:
  kp: [1600.0, 1600.0, 400.0]  # [1/s^2]
  kd: [64.0, 64.0, 32.0]  # [1/s]
  ki: [800.0, 800.0, 100.0]  # [1/s^3]
  scaling: inertia
  integral_limit: 0.5  # [rad s]
