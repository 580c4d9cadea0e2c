"""Paper pipeline: the paper's sweep (§IV budget, 50 particles x 100 iterations), then reports/paper/.

    python pipelines/paper.py [--seeds 20] [--other-seeds 10] [--layouts paper,sparse,dense,static]
                              [--variants classic,tviw,sapso,de,cmaes,lhs] [--workers 2]
                              [--launcher joblib] [--override KEY=VALUE ...]
                              [--sweep-dir multirun/paper] [--out reports/paper] [--skip-sweep]

Two Hydra sweeps with ``experiment=paper`` and the joblib launcher (``--workers`` processes, numba
threads = cores // workers in each), or any other ``--launcher`` (``hydra/launcher=<name>``, e.g.
``ray_cluster`` to run on an existing Ray cluster at ``$RAY_ADDRESS``; ``--workers`` then does not
apply). ``--override`` passes a Hydra override to both sweeps (repeatable), e.g.
``--override hydra.launcher.ray.remote.num_cpus=2``. The sweep directories are passed as absolute
paths, so workers on other machines write to the same place (it must be a shared file system):

1. layout ``paper``: every variant x seeds 0 .. ``--seeds``-1, into ``<sweep-dir>/paper``;
2. the other layouts of ``--layouts``: every variant x seeds 0 .. ``--other-seeds``-1, into
   ``<sweep-dir>/others``;

then ``python -m pso_payload.report <sweep-dir>/paper <sweep-dir>/others --out reports/paper``.
Resumable: rerunning skips every job whose complete outputs exist for the same config, so an
interrupted run continues where it stopped (and ``--seeds 20`` adds seeds 10-19 only). A failed
job does not stop the sweep; the report lists it. Prints how long each stage took.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(cmd: list[str], failed_jobs_ok: bool = False) -> int:
    """Run a stage; stop on an error, except exit status 1 of a sweep (some jobs failed: the report lists them)."""
    print("+", " ".join(cmd), flush=True)
    code = subprocess.run(cmd, cwd=ROOT).returncode
    if code and not (failed_jobs_ok and code == 1):
        raise SystemExit(code)
    return code


def sweep(sweep_dir: str, variants: str, layouts: list[str], seeds: int, workers: int, launcher: str = "joblib",
          overrides: list[str] | None = None) -> int:
    pool = [f"hydra.launcher.n_jobs={workers}"] if launcher == "joblib" else []
    return run([sys.executable, "-m", "pso_payload.run", "-m", "experiment=paper", f"variant={variants}",
                "layout=" + ",".join(layouts), "seed=" + ",".join(map(str, range(seeds))), f"hydra/launcher={launcher}",
                *pool, f"hydra.sweep.dir={(ROOT / sweep_dir).resolve()}", "job.progress=false", *(overrides or [])],
               failed_jobs_ok=True)


def main(argv=None) -> int:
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
    a = ap.parse_args(argv)
    layouts = [x for x in a.layouts.split(",") if x]
    others = [x for x in layouts if x != "paper"]
    dirs = ([f"{a.sweep_dir}/paper"] if "paper" in layouts and a.seeds > 0 else []) + \
           ([f"{a.sweep_dir}/others"] if others and a.other_seeds > 0 else [])
    t0 = time.perf_counter()
    times = {}
    failed = 0
    if not a.skip_sweep:
        if "paper" in layouts and a.seeds > 0:
            failed |= sweep(f"{a.sweep_dir}/paper", a.variants, ["paper"], a.seeds, a.workers, a.launcher, a.override)
            times["sweep paper"] = time.perf_counter() - t0
        if others and a.other_seeds > 0:
            t = time.perf_counter()
            failed |= sweep(f"{a.sweep_dir}/others", a.variants, others, a.other_seeds, a.workers, a.launcher,
                            a.override)
            times["sweep " + ",".join(others)] = time.perf_counter() - t
    dirs = [d for d in dirs if (ROOT / d).is_dir()]
    if not dirs:
        print(f"paper pipeline: no sweep directory under {a.sweep_dir}", file=sys.stderr)
        return 2
    t = time.perf_counter()
    run([sys.executable, "-m", "pso_payload.report", *dirs, "--out", a.out])
    times["report"] = time.perf_counter() - t
    total = time.perf_counter() - t0
    print("paper pipeline: " + ", ".join(f"{k} {v / 60:.1f} min" for k, v in times.items())
          + f"; total {total / 60:.1f} min ({total:.0f} s) -> {a.out}/README.md"
          + (" (some jobs failed: see the report's not_used table)" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
