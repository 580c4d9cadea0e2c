# IAPF virtual leader (= leader.LeaderParams()): eq 19 with damping and limits.
rho0: 5.0  # obstacle influence distance [m]
n_exp: 1.0  # goal-distance exponent n: 0, 0.5, 1 or 2
damping: 1.0  # leader damping c [1/s]
v_max: 2.0  # leader speed limit [m/s]
a_max: 2.0  # leader acceleration limit [m/s^2]
rho_min: 0.05  # floor on rho in the 1/rho terms [m]
stuck_speed: 0.02  # stuck: slower than this [m/s] ...
stuck_time: 5.0  # ... for this long [s] ...
stuck_radius: 1.0  # ... farther than this from the target [m]
