# Quadrotor and 3-link cable, paper §IV (SI units).
m_q: 0.775  # [kg]
inertia: [0.577e-2, 0.577e-2, 1.05e-2]  # diag J [kg m^2]
link_masses: [0.05, 0.05, 0.25]  # m_1..m_n [kg], the last one is the payload
link_lengths: [0.25, 0.25, 0.25]  # l_1..l_n [m]
g: 9.81  # [m/s^2]
body_radius: 0.25  # quadrotor collision sphere [m]
payload_radius: 0.05  # payload collision sphere [m]
max_thrust_to_weight: 2.5  # f_max = ratio * M_T * g
