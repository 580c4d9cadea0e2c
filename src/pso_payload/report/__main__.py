"""``python -m pso_payload.report SWEEP_DIR ... --out reports/NAME`` (see report/build.py)."""

from .build import main

raise SystemExit(main())
