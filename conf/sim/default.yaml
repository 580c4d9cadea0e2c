# Closed-loop simulation: closed_loop.SimConfig() exactly. The schema takes every field and its
# default from the dataclass, so this file sets nothing; override any field, e.g. sim.dt=0.005,
# sim.horizon=60, sim.disturbance=gusts. See all values: python -m pso_payload.run --cfg job
