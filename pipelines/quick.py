"""Quick pipeline (smoke run): a tiny sweep of every variant, then its report into multirun/quick/report.

    python pipelines/quick.py [--update] [--sweep-dir multirun/quick] [--out DIR] [--seeds 2] [--workers 2]
                              [--skip-sweep] [--dry-run]

The quick study (``conf/study/quick.yaml``, ``python -m pso_payload.study quick``): ``experiment=quick``
(6 particles x 3 iterations per job), variants classic, tviw, sapso, de, seeds 0 .. N-1, joblib with 2
workers, then ``python -m pso_payload.report <sweep dir> --out <out>``. Resumable. The report goes to a
scratch directory (``multirun/quick/report``, not committed) unless ``--update`` asks for the committed
``reports/quick/``: from the same code that is rebuilt byte for byte except ``PROVENANCE.md`` and
``provenance.csv``.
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
    ap.add_argument("--sweep-dir", default="multirun/quick", help="Hydra sweep directory (relative to the repository)")
    ap.add_argument("--update", action="store_true", help="write the committed report reports/quick/ (default: a "
                    "scratch directory, multirun/quick/report)")
    ap.add_argument("--out", default=None, help="report directory (overrides --update's reports/quick)")
    ap.add_argument("--seeds", type=int, default=2, help="seeds 0 .. N-1")
    ap.add_argument("--workers", type=int, default=2, help="joblib workers")
    ap.add_argument("--skip-sweep", action="store_true", help="only rebuild the report from existing jobs")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    out = a.out or ("reports/quick" if a.update else "multirun/quick/report")
    settings = [("sweep_dir", a.sweep_dir), ("out", out), ("seeds", a.seeds), ("workers", a.workers)]
    return script("quick", ROOT, settings, " ".join(["python pipelines/quick.py", *argv]), skip_sweep=a.skip_sweep,
                  dry_run=a.dry_run)


if __name__ == "__main__":
    raise SystemExit(main())
