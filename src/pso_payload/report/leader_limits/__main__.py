"""``python -m pso_payload.report.leader_limits SWEEP_DIR --out reports/leader_limits`` (leader_limits/build.py)."""

from .build import main

raise SystemExit(main())
