"""``python -m pso_payload.run [overrides] [-m]``: the Hydra pipeline (see pipeline/run.py)."""

from .pipeline.run import main

if __name__ == "__main__":
    main()
