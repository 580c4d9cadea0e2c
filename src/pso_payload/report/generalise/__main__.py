"""``python -m pso_payload.report.generalise SWEEP_DIR ... --out reports/generalise`` (generalise/build.py)."""

from .build import main

raise SystemExit(main())
