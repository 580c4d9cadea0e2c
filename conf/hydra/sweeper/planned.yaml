# The default sweeper (conf/config.yaml): Hydra's basic sweeper without its second composition of every job before
# launch, which `python -m pso_payload.run` has already done (src/hydra_plugins/pso_payload_launcher/planned_sweeper.py).
# `hydra/sweeper=basic` selects Hydra's own. The fields are the basic sweeper's.
_target_: hydra_plugins.pso_payload_launcher.planned_sweeper.PlannedBasicSweeper
max_batch_size: null
params: null
