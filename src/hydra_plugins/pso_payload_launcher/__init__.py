"""pso-payload's Hydra plugins (Hydra loads plugins only from the ``hydra_plugins`` package): the joblib
launcher whose sweep survives a killed worker (resilient_joblib.py, ``hydra/launcher=joblib``) and the basic
sweeper that does not compose every job a second time (planned_sweeper.py, ``hydra/sweeper=planned``, the
default)."""
