"""Planner ablation (issue 20): the paper's leader, each option alone and all together, robust tuning,
held-out evaluation, reports/planners/.

    python pipelines/planners.py [--set KEY=VALUE ...] [--skip-sweep] [--dry-run]

The planners study (``conf/study/planners.yaml``, ``python -m pso_payload.study planners``); ``--set``
takes the study file's keys (planners, layouts, seeds, train, particles, iterations, scenarios, workers,
sweep_dir, out). The plan and its cost are printed first (``--dry-run``: only that). Resumable.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

from pso_payload.pipeline.study.cli import script

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a study key (YAML value)")
    ap.add_argument("--skip-sweep", action="store_true", help="only evaluate and report existing jobs")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    settings = []
    for item in a.set:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--set needs KEY=VALUE, got {item!r}")
        settings.append((key, yaml.safe_load(value)))
    return script("planners", ROOT, settings, " ".join(["python pipelines/planners.py", *argv]),
                  skip_sweep=a.skip_sweep, dry_run=a.dry_run)


if __name__ == "__main__":
    raise SystemExit(main())
