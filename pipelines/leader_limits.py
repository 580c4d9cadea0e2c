"""Leader-limit study: how the leader's speed limit decides what J measures, then reports/leader_limits/.

    python pipelines/leader_limits.py [--speeds 2,2.5,3,4,5] [--seeds 2] [--workers 2]
                                      [--sweep-dir multirun/leader_limits] [--out reports/leader_limits]
                                      [--skip-sweep] [--dry-run]

The leader_limits study (``conf/study/leader_limits.yaml``, ``python -m pso_payload.study leader_limits``):
DE on `paper` (50 x 40 = 2,000 evaluations per seed) with the default settings but no swing limit
(``sim.swing_limit=3.14``) at every leader speed limit ``planner.v_max`` (the acceleration limit stays the
vehicle-derived 3.36 m/s^2), and the planner's evaluation point (``planner.feedback``: vehicle, leader)
at the default limits into ``<sweep-dir>_feedback``. The report gives, per speed, the best J, the speed
floor and its share of J, the optimum's swing, clearance, settling time and status.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pso_payload.pipeline.study.cli import script

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", default="2,2.5,3,4,5", help="leader speed limits [m/s] (the 60 s horizon needs >= 1.5)")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sweep-dir", default="multirun/leader_limits")
    ap.add_argument("--out", default="reports/leader_limits")
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    settings = [("speeds", [x for x in a.speeds.split(",") if x]), ("seeds", a.seeds),
                ("workers", a.workers), ("sweep_dir", a.sweep_dir), ("out", a.out)]
    return script("leader_limits", ROOT, settings, " ".join(["python pipelines/leader_limits.py", *argv]),
                  skip_sweep=a.skip_sweep, dry_run=a.dry_run)


if __name__ == "__main__":
    raise SystemExit(main())
