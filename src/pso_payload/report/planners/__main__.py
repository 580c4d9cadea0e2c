"""``python -m pso_payload.report.planners SWEEP_DIR ... --out reports/planners`` (planners/build.py)."""

from .build import main

raise SystemExit(main())
