# IAPF virtual leader: leader.LeaderParams() exactly (eq 19 with damping and speed/acceleration
# limits; fields and defaults come from the dataclass). Override e.g. planner.rho0=4.
# See all values: python -m pso_payload.run --cfg job
