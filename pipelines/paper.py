"""Paper pipeline: the paper's sweep (§IV budget, 50 particles x 100 iterations), then reports/paper/.

    python pipelines/paper.py [--seeds 20] [--other-seeds 10] [--layouts paper,sparse,dense,static]
                              [--variants classic,tviw,sapso,de,cmaes,lhs] [--workers 2]
                              [--launcher joblib] [--override KEY=VALUE ...]
                              [--sweep-dir multirun/paper] [--out reports/paper] [--skip-sweep] [--dry-run]

The paper study (``conf/study/paper.yaml``, ``python -m pso_payload.study paper``): ``experiment=paper``,
every variant, (1) layout ``paper`` x seeds 0 .. ``--seeds``-1 into ``<sweep-dir>/paper``, (2) the other
layouts x seeds 0 .. ``--other-seeds``-1 into ``<sweep-dir>/others``, joblib with ``--workers`` processes
or any other ``--launcher`` (e.g. ``ray_cluster`` with ``$RAY_ADDRESS``; the sweep directories are
absolute, so they must be on a shared file system), ``--override`` a Hydra override for both sweeps
(repeatable); then ``python -m pso_payload.report <the sweeps> --out reports/paper``. Resumable; a
failed job does not stop the sweep (the report lists it, the pipeline exits 1).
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
    ap.add_argument("--seeds", type=int, default=20, help="seeds on the paper layout (0 .. N-1)")
    ap.add_argument("--other-seeds", type=int, default=10, help="seeds on every other layout")
    ap.add_argument("--layouts", default="paper,sparse,dense,static", help="comma-separated layouts")
    ap.add_argument("--variants", default="classic,tviw,sapso,de,cmaes,lhs",
                    help="comma-separated variants (the paper's three, then the baselines DE, CMA-ES, LHS)")
    ap.add_argument("--workers", type=int, default=2, help="joblib workers")
    ap.add_argument("--launcher", default="joblib", help="hydra/launcher option: joblib, basic, ray_local, ray_cluster, "
                    "slurm, ...")
    ap.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                    help="Hydra override passed to both sweeps (repeatable)")
    ap.add_argument("--sweep-dir", default="multirun/paper", help="root of the two sweep directories")
    ap.add_argument("--out", default="reports/paper", help="report directory")
    ap.add_argument("--skip-sweep", action="store_true", help="only rebuild the report from existing jobs")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    settings = [("seeds", a.seeds), ("other_seeds", a.other_seeds), ("layouts", _list(a.layouts)),
                ("variants", _list(a.variants)), ("workers", a.workers), ("launcher", a.launcher),
                ("overrides", a.override), ("sweep_dir", a.sweep_dir), ("out", a.out)]
    return script("paper", ROOT, settings, " ".join(["python pipelines/paper.py", *argv]), skip_sweep=a.skip_sweep, dry_run=a.dry_run)


def _list(text: str) -> list[str]:
    return [x for x in text.split(",") if x]


if __name__ == "__main__":
    raise SystemExit(main())
