"""Are stored jobs what this tree's code computes? Fly each job again from its own overrides and compare.

    PYTHONPATH=src python benchmarks/job_identity.py JOB_DIR [JOB_DIR ...] [--work DIR]

Each job directory's ``.hydra/overrides.yaml`` is run again with ``python -m pso_payload.run`` (``job.record=false``,
into ``--work``) and compared with the stored job: the config hash, the summary's J, status, best fitness and
gains, and every evaluation of ``particles.parquet`` (gains, fitness, pruned flag) must be identical, bit for bit.
Prints one line per job with both wall times (the stored one is the study's, under whatever load it ran) and
exits 1 if any job differs. Used to show that a change of how flights are computed (the lane kernel,
docs/model.md §15) leaves the committed studies' jobs as they are.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import yaml

SUMMARY = ("config_hash", "J", "status", "best_fitness", "gains", "evaluations")
PARTICLES = ("iteration", "particle", "k_mx", "k_my", "k_mz", "k_tx", "k_ty", "k_tz", "fitness", "pruned")


def rerun(job: Path, work: Path) -> Path:
    """Run the job's overrides again as a one-job sweep in ``work``; returns the job's directory."""
    overrides = [o for o in yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text())
                 if not o.startswith(("job.record=", "hydra."))]
    sweep = work / f"job{len(list(work.iterdir()))}"  # job names hold '=' and ',', which an override value cannot
    overrides = [o for o in overrides if not o.startswith("job.progress=")]
    subprocess.run([sys.executable, "-m", "pso_payload.run", *overrides, "job.record=false", "job.progress=false",
                    f"hydra.sweep.dir={sweep}"], check=True, capture_output=True, text=True)
    (out,) = (d.parent for d in sweep.glob("*/summary.json"))
    return out


def differences(old: Path, new: Path) -> list[str]:
    """What differs between the stored job ``old`` and its rerun ``new`` (empty: identical)."""
    a, b = (json.loads((d / "summary.json").read_text()) for d in (old, new))
    diff = [f"summary.{k}: {a.get(k)!r} != {b.get(k)!r}" for k in SUMMARY if a.get(k) != b.get(k)]
    pa, pb = (pq.read_table(d / "particles.parquet") for d in (old, new))
    for col in PARTICLES:
        x, y = (np.asarray(t.column(col).to_numpy(zero_copy_only=False)) for t in (pa, pb))
        if x.shape != y.shape or not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            diff.append(f"particles.{col}")
    return diff


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("jobs", nargs="+", type=Path)
    ap.add_argument("--work", type=Path, default=None, help="where the reruns go (default: a temporary directory)")
    args = ap.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="job_identity-"))
    bad = 0
    for job in args.jobs:
        new = rerun(job, work)
        diff = differences(job, new)
        walls = [json.loads((d / "summary.json").read_text())["wall_time_s"] for d in (job, new)]
        print(f"{'same' if not diff else 'DIFFERENT'}  {job}  (wall stored {walls[0]:.1f} s, now {walls[1]:.1f} s)"
              + ("".join(f"\n    {d}" for d in diff)))
        bad += bool(diff)
    print(f"{len(args.jobs) - bad} of {len(args.jobs)} job(s) identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
