"""pso-payload's Hydra plugins (Hydra loads launchers only from the ``hydra_plugins`` package): the joblib
launcher whose sweep survives a killed worker (resilient_joblib.py, ``hydra/launcher=joblib``)."""
