"""``python -m pso_payload.evaluate SWEEP_DIR ...``: held-out evaluation (see pipeline/evaluate.py)."""

from .pipeline.evaluate import main

if __name__ == "__main__":
    raise SystemExit(main())
