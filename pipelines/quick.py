"""Quick pipeline (smoke run): a tiny sweep of every variant, then the report into reports/quick/.

    python pipelines/quick.py [--sweep-dir multirun/quick] [--out reports/quick] [--seeds 2] [--workers 2]
                              [--skip-sweep]

The quick study (``conf/study/quick.yaml``, ``python -m pso_payload.study quick``): ``experiment=quick``
(6 particles x 3 iterations per job), variants classic, tviw, sapso, de, seeds 0 .. N-1, joblib with 2
workers, then ``python -m pso_payload.report <sweep dir> --out reports/quick``. Resumable.
``reports/quick/`` is committed: from the same code it is rebuilt byte for byte except ``PROVENANCE.md``
and ``provenance.csv``.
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
    ap.add_argument("--out", default="reports/quick", help="report directory")
    ap.add_argument("--seeds", type=int, default=2, help="seeds 0 .. N-1")
    ap.add_argument("--workers", type=int, default=2, help="joblib workers")
    ap.add_argument("--skip-sweep", action="store_true", help="only rebuild the report from existing jobs")
    a = ap.parse_args(argv)
    settings = [("sweep_dir", a.sweep_dir), ("out", a.out), ("seeds", a.seeds), ("workers", a.workers)]
    return script("quick", ROOT, settings, " ".join(["python pipelines/quick.py", *argv]), skip_sweep=a.skip_sweep)


if __name__ == "__main__":
    raise SystemExit(main())
