"""``python -m pso_payload.report.reference SWEEP_DIR ... --out reports/reference`` (reference/build.py)."""

from .build import main

raise SystemExit(main())
