"""Reference optima: a best-known J for every layout from a search at 20x the paper's budget, then reports/reference/.

    python pipelines/reference.py [--layouts paper,sparse,dense,static] [--factor 20] [--workers 2]
                                  [--sweep-dir multirun/reference] [--out reports/reference]
                                  [--also SWEEP_DIR ...] [--skip-sweep] [--dry-run]

The reference study (``conf/study/reference.yaml``, ``python -m pso_payload.study reference``): per
layout, DE (population 100) and CMA-ES (BIPOP restarts, popsize 50) with the default settings, seed 0,
``--factor`` x 5,000 evaluations each, into ``<sweep-dir>/{de,cmaes}``; the best J per layout (of these
and of the jobs under ``--also`` with the default settings: only the optimiser, its budget and the seed
may differ) becomes ``reports/reference/best_known.json``, which the paper and budget reports read.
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
    ap.add_argument("--layouts", default="paper,sparse,dense,static")
    ap.add_argument("--factor", type=int, default=20, help="budget in multiples of the paper's 5,000 evaluations")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sweep-dir", default="multirun/reference", help="sweep root (relative to the repository)")
    ap.add_argument("--out", default="reports/reference")
    ap.add_argument("--also", action="append", default=[], metavar="SWEEP_DIR",
                    help="another sweep directory whose jobs with the default settings count too (repeatable), "
                         "e.g. multirun/leader_limits_feedback")
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    settings = [("layouts", [x for x in a.layouts.split(",") if x]), ("factor", a.factor), ("workers", a.workers),
                ("sweep_dir", a.sweep_dir), ("out", a.out), ("also", a.also)]
    return script("reference", ROOT, settings, " ".join(["python pipelines/reference.py", *argv]),
                  skip_sweep=a.skip_sweep, dry_run=a.dry_run)


if __name__ == "__main__":
    raise SystemExit(main())
