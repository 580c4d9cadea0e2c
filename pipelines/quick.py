"""Quick pipeline (smoke run): a tiny sweep of every variant, then the report into reports/quick/.

    python pipelines/quick.py [--sweep-dir multirun/quick] [--out reports/quick] [--seeds 2] [--skip-sweep]

Runs ``python -m pso_payload.run -m experiment=quick variant=classic,tviw,sapso,de seed=0,1`` (6
particles x 3 iterations per job, joblib launcher with 2 workers), then
``python -m pso_payload.report <sweep dir> --out reports/quick``. Rerunning resumes: the job
pipeline skips jobs whose complete outputs exist for the same config.

``reports/quick/`` is committed: from the same code it is rebuilt byte for byte except
``PROVENANCE.md`` and ``provenance.csv`` (commits and wall times), so ``git diff`` after a run shows
only what changed in the results (and that block).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = "classic,tviw,sapso,de"


def run(cmd: list[str], failed_jobs_ok: bool = False) -> int:
    """Run a stage; stop on an error, except exit status 1 of a sweep (some jobs failed: the report lists them)."""
    print("+", " ".join(cmd), flush=True)
    code = subprocess.run(cmd, cwd=ROOT).returncode
    if code and not (failed_jobs_ok and code == 1):
        raise SystemExit(code)
    return code


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sweep-dir", default="multirun/quick", help="Hydra sweep directory (relative to the repository)")
    ap.add_argument("--out", default="reports/quick", help="report directory")
    ap.add_argument("--seeds", type=int, default=2, help="seeds 0 .. N-1")
    ap.add_argument("--workers", type=int, default=2, help="joblib workers")
    ap.add_argument("--skip-sweep", action="store_true", help="only rebuild the report from existing jobs")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    failed = 0
    if not a.skip_sweep:
        failed = run([sys.executable, "-m", "pso_payload.run", "-m", "experiment=quick", f"variant={VARIANTS}",
                      "seed=" + ",".join(map(str, range(a.seeds))), "hydra/launcher=joblib",
                      f"hydra.launcher.n_jobs={a.workers}", f"hydra.sweep.dir={a.sweep_dir}", "job.progress=false"],
                     failed_jobs_ok=True)
    t1 = time.perf_counter()
    run([sys.executable, "-m", "pso_payload.report", a.sweep_dir, "--out", a.out])
    t2 = time.perf_counter()
    print(f"quick pipeline: sweep {t1 - t0:.1f} s, report {t2 - t1:.1f} s, total {t2 - t0:.1f} s -> {a.out}/README.md"
          + (" (some jobs failed: see the report's not_used table)" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
