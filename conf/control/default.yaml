# Position (sliding mode) and attitude (PID) presets of the simulator: closed_loop.ControlParams()
# exactly (fields and defaults come from the dataclasses). Override e.g.
# control.position.lam=[1,1,1.5]. See all values: python -m pso_payload.run --cfg job
