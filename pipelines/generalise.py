"""Generalisation pipeline: per-scenario (K = 1) against robust (K = 8) tuning, held-out evaluation, reports/generalise/.

    python pipelines/generalise.py [--variants classic,cmaes] [--seeds 3] [--layouts paper,static]
                                   [--train 1,8] [--scenarios 100] [--experiment paper]
                                   [--particles N] [--iterations N] [--workers 2]
                                   [--sweep-dir multirun/generalise] [--out reports/generalise]
                                   [--skip-sweep] [--force] [--dry-run]

The generalise study (``conf/study/generalise.yaml``, ``python -m pso_payload.study generalise``): one
sweep of variants x layout families x seeds x K with ``scenario=robust scenario.train=1,8`` (K = 1 is
``scenario.train=1``, not ``scenario=single``: then K is the only difference, pipelines/README.md), no
recording; ``python -m pso_payload.evaluate`` on every complete job with M = ``--scenarios`` held-out
scenarios (heldout.rrd for one job per family; ``--force`` re-evaluates matching evaluations); then
``python -m pso_payload.report.generalise``. The plan and its cost are printed first (``--dry-run``:
only that). Resumable.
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
    ap.add_argument("--variants", default="classic,cmaes", help="comma-separated variants (default classic,cmaes)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1 per variant, family and K")
    ap.add_argument("--layouts", default="paper,static", help="comma-separated layout families")
    ap.add_argument("--train", default="1,8", help="comma-separated K (training scenarios per evaluation)")
    ap.add_argument("--scenarios", type=int, default=100, help="M held-out scenarios per job")
    ap.add_argument("--experiment", default="paper", help="experiment config (budget, settings) of the jobs")
    ap.add_argument("--particles", type=int, default=None, help="override budget.particles")
    ap.add_argument("--iterations", type=int, default=None, help="override budget.iterations")
    ap.add_argument("--workers", type=int, default=2, help="joblib workers")
    ap.add_argument("--sweep-dir", default="multirun/generalise", help="Hydra sweep directory")
    ap.add_argument("--out", default="reports/generalise", help="report directory")
    ap.add_argument("--skip-sweep", action="store_true", help="only evaluate and report existing jobs")
    ap.add_argument("--force", action="store_true", help="re-evaluate jobs whose evaluation already matches")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    if not 1 <= a.scenarios <= 10_000:
        ap.error(f"--scenarios must be in [1, 10000], got {a.scenarios}")
    try:
        train = sorted({int(x) for x in a.train.split(",") if x.strip()})
    except ValueError:
        ap.error(f"--train must be comma-separated integers, got {a.train!r}")
    if not train or train[0] < 1:
        ap.error(f"--train must be integers >= 1, got {a.train!r}")
    settings = [("variants", _list(a.variants)), ("seeds", a.seeds), ("layouts", _list(a.layouts)), ("train", train),
                ("scenarios", a.scenarios), ("experiment", a.experiment), ("particles", a.particles),
                ("iterations", a.iterations), ("workers", a.workers), ("sweep_dir", a.sweep_dir), ("out", a.out),
                ("evaluate.force", a.force)]
    return script("generalise", ROOT, settings, " ".join(["python pipelines/generalise.py", *argv]),
                  skip_sweep=a.skip_sweep, dry_run=a.dry_run)


def _list(text: str) -> list[str]:
    return [x for x in text.split(",") if x]


if __name__ == "__main__":
    raise SystemExit(main())
