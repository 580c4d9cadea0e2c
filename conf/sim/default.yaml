# Closed-loop simulation (= closed_loop.SimConfig()), SI units.
dt: 0.005  # [s], <= 0.02 (RK4 stability)
horizon: 60.0  # [s]
early_stop: true  # stop a settled flight (the rest of J is completed analytically)
stop_radius: 0.05  # [m]
stop_speed: 0.05  # [m/s]
stop_hold: 2.0  # [s]
settle_radius: 0.25  # settling time: last time |e| > this [m]
tilt_limit: 1.2  # diverged beyond this tilt [rad]
position_limit: 1.0e4  # [m]
clearance_cap: 10.0  # [m]
penalty_scale: 1.0  # failure penalty, units of the do-nothing cost
disturbance: none  # none | constant | gusts
force_dis: [0.0, 0.0, 0.0]  # [N]
torque_dis: [0.0, 0.0, 0.0]  # [N m]
gust_std: 0.5  # [N]
gust_tau: 2.0  # [s]
disturbance_seed: 0
record_every: 4  # the recorded best flight keeps every k-th step
