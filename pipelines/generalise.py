"""Generalisation pipeline: per-scenario (K = 1) against robust (K = 8) tuning, held-out evaluation, reports/generalise/.

    python pipelines/generalise.py [--variants classic] [--planner all] [--seeds 10] [--layouts paper,static]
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
only that). Resumable. A flag not given keeps the study file's value (conf/study/generalise.yaml: its
defaults and their cost are stated there).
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
    ap.add_argument("--variants", help="comma-separated variants (study file: classic)")
    ap.add_argument("--planner", help="the leader of every job, a conf/planner name (study file: none, the paper's; "
                    "e.g. all with --sweep-dir multirun/generalise_all --out reports/generalise_all)")
    ap.add_argument("--seeds", type=int, help="seeds 0 .. N-1 per variant, family and K (study file: 10)")
    ap.add_argument("--layouts", help="comma-separated layout families (study file: paper,static)")
    ap.add_argument("--train", help="comma-separated K, training scenarios per evaluation (study file: 1,8)")
    ap.add_argument("--scenarios", type=int, help="M held-out scenarios per job (study file: 100)")
    ap.add_argument("--experiment", help="experiment config (budget, settings) of the jobs (study file: paper)")
    ap.add_argument("--particles", type=int, default=None, help="override budget.particles")
    ap.add_argument("--iterations", type=int, default=None, help="override budget.iterations")
    ap.add_argument("--workers", type=int, help="joblib workers (study file: 2)")
    ap.add_argument("--sweep-dir", help="Hydra sweep directory (study file: multirun/generalise)")
    ap.add_argument("--out", help="report directory (study file: reports/generalise)")
    ap.add_argument("--skip-sweep", action="store_true", help="only evaluate and report existing jobs")
    ap.add_argument("--force", action="store_true", help="re-evaluate jobs whose evaluation already matches")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    if a.scenarios is not None and not 1 <= a.scenarios <= 10_000:
        ap.error(f"--scenarios must be in [1, 10000], got {a.scenarios}")
    train = None
    if a.train is not None:
        try:
            train = sorted({int(x) for x in a.train.split(",") if x.strip()})
        except ValueError:
            ap.error(f"--train must be comma-separated integers, got {a.train!r}")
        if not train or train[0] < 1:
            ap.error(f"--train must be integers >= 1, got {a.train!r}")
    given = [("variants", _list(a.variants) if a.variants else None), ("planner", a.planner), ("seeds", a.seeds),
             ("layouts", _list(a.layouts) if a.layouts else None), ("train", train), ("scenarios", a.scenarios),
             ("experiment", a.experiment), ("particles", a.particles), ("iterations", a.iterations),
             ("workers", a.workers), ("sweep_dir", a.sweep_dir), ("out", a.out),
             ("evaluate.force", a.force if a.force else None)]
    settings = [(k, v) for k, v in given if v is not None]
    return script("generalise", ROOT, settings, " ".join(["python pipelines/generalise.py", *argv]),
                  skip_sweep=a.skip_sweep, dry_run=a.dry_run)


def _list(text: str) -> list[str]:
    return [x for x in text.split(",") if x]


if __name__ == "__main__":
    raise SystemExit(main())
