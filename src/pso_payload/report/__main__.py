"""``python -m pso_payload.report SWEEP_DIR ... --out reports/NAME`` (the paper report, report/paper/build.py)."""

from .paper.build import main

raise SystemExit(main())
