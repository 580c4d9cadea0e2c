"""``python -m pso_payload.runs DIR ...``: the runs table (see pipeline/runs.py)."""

from .pipeline.runs import main

if __name__ == "__main__":
    raise SystemExit(main())
