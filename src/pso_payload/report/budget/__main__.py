"""``python -m pso_payload.report.budget SWEEP_DIR ... --out reports/budget`` (budget/build.py)."""

from .build import main

raise SystemExit(main())
