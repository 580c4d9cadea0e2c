"""Generalisation pipeline: per-scenario (K = 1) against robust (K = 8) tuning, held-out evaluation, reports/generalise/.

    python pipelines/generalise.py [--variants classic,cmaes] [--seeds 3] [--layouts paper,static]
                                   [--train 1,8] [--scenarios 100] [--experiment paper]
                                   [--particles N] [--iterations N] [--workers 2]
                                   [--sweep-dir multirun/generalise] [--out reports/generalise]
                                   [--skip-sweep] [--force] [--dry-run]

1. One Hydra sweep of ``python -m pso_payload.run`` into ``<sweep-dir>`` (joblib launcher,
   ``job.record=false``): variants x layout families x seeds 0 .. N-1 x K, with
   ``scenario=robust scenario.train=1,8``. Both modes draw their training scenarios from the
   family (new obstacle fields, moving-obstacle speeds and headings) with the same initial-state
   noise (conf/scenario/robust.yaml: 0.3 m, 0.05 rad, 0.1 rad), the same CVaR_0.75 aggregate
   (over one scenario it is that scenario's J) and the same held-out settings, so the only
   difference between a per-scenario and a robust job of one variant and seed is K. Not
   ``scenario=single``: that tunes on the named layout's own field without noise, so K, the
   field distribution and the noise would all differ at once, and its held-out scenarios would be
   drawn without noise, i.e. not the robust jobs' scenarios (no paired comparison). Each K = 1
   job tunes on its own draw (training seeds come from the job seed; the K = 1 draw is not one of
   the K = 8 draws), so the per-scenario seeds also sample the spread over single draws.
2. ``python -m pso_payload.evaluate`` on every complete job: M = ``--scenarios`` held-out
   scenarios (seeds 1e9 + m, the same for every job of a family), the tuned gains and the two
   references; ``--record`` (heldout.rrd) for one job per family only (the largest K, the first
   variant, the lowest seed), to keep the files small. A job whose evaluation.json matches it is
   skipped (``--force`` re-evaluates).
3. ``python -m pso_payload.report.generalise <sweep-dir> --out <out>``.

Default choice (to fit about 30 minutes on a 2-core machine): classic PSO (the paper's) and
CMA-ES (the strongest baseline; it does not prune, so it is the dearer one), 3 seeds, `paper` and
`static`, K in {1, 8}, the paper's budget (``experiment=paper``: 50 particles x 100 iterations
= 5,000 evaluations per job), M = 100: 24 jobs, 12 x 5,000 + 12 x 40,000 = 540,000 tuning
flights (0.36x the 1,500,000 of the paper pipeline's 300 jobs) and 7,200 held-out flights; the
robust jobs fly 89 % of the tuning flights. ``--dry-run`` prints the plan and this cost. Resumable:
rerunning skips complete jobs (Hydra resume) and matching evaluations; more seeds run only the
new ones.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = "classic,cmaes"
REFERENCE_DT_STEPS = 10  # the 1 ms assessment flight is ~10 flights at 10 ms (no early stop)


def run(cmd: list[str], check: bool = True) -> int:
    print("+", " ".join(cmd), flush=True)
    return subprocess.run(cmd, cwd=ROOT, check=check).returncode


def parse_ints(text: str, name: str, low: int) -> list[int]:
    try:
        values = sorted({int(x) for x in text.split(",") if x.strip()})
    except ValueError:
        raise SystemExit(f"generalise pipeline: {name} must be comma-separated integers, got {text!r}") from None
    if not values or values[0] < low:
        raise SystemExit(f"generalise pipeline: {name} must be integers >= {low}, got {text!r}")
    return values


def budget(a) -> tuple[int, int]:
    """(particles, iterations) of the jobs: the experiment's, or the overrides."""
    from pso_payload.pipeline.config import compose

    cfg = compose([f"experiment={a.experiment}", "scenario=robust",
                   *([f"pso.particles={a.particles}"] if a.particles else []),
                   *([f"pso.iterations={a.iterations}"] if a.iterations else [])])
    return int(cfg.pso.particles), int(cfg.pso.iterations)


def plan(a) -> dict:
    """The sweep and its cost in closed-loop flights (see the module docstring)."""
    from pso_payload.optim.registry import entry

    variants = [v for v in a.variants.split(",") if v]
    for v in variants:
        entry(v)  # ValueError naming the allowed variants
    layouts = [x for x in a.layouts.split(",") if x]
    if not variants or not layouts or a.seeds < 1:
        raise SystemExit("generalise pipeline: --variants and --layouts must name at least one, --seeds >= 1")
    ks = parse_ints(a.train, "--train", 1)
    particles, iterations = budget(a)
    per_k = len(variants) * len(layouts) * a.seeds
    b = particles * iterations
    tuning = {k: per_k * b * k for k in ks}
    held = per_k * len(ks) * a.scenarios * 3
    extra = sum(per_k * k * (2 + REFERENCE_DT_STEPS) for k in ks)
    return {"variants": variants, "layouts": layouts, "train": ks, "particles": particles, "iterations": iterations,
            "jobs": per_k * len(ks), "jobs_per_k": per_k, "tuning": tuning, "held_out": held, "extra": extra,
            "total": sum(tuning.values()) + held + extra}


def print_plan(p: dict, a) -> None:
    b = p["particles"] * p["iterations"]
    print(f"generalise: {','.join(p['variants'])} x {','.join(p['layouts'])} x seeds 0-{a.seeds - 1} x K in "
          f"{{{', '.join(map(str, p['train']))}}} = {p['jobs']} jobs, {p['particles']} x {p['iterations']} = {b:,} "
          f"evaluations each (experiment={a.experiment})")
    for k, n in p["tuning"].items():
        print(f"  tuning K = {k}: {p['jobs_per_k']} jobs x {b:,} evaluations x {k} scenario(s) = {n:,} flights")
    print(f"  held-out evaluation: {p['jobs']} jobs x {a.scenarios} scenarios x 3 gain vectors = {p['held_out']:,} "
          "flights")
    print(f"  re-flights and the 1 ms assessment of the best gains: ~{p['extra']:,} flight-equivalents")
    print(f"generalise: ~{p['total']:,} closed-loop flights in all (the paper pipeline: 1,500,000)")


def sweep(p: dict, a) -> None:
    run([sys.executable, "-m", "pso_payload.run", "-m", f"experiment={a.experiment}",
         "variant=" + ",".join(p["variants"]), "layout=" + ",".join(p["layouts"]),
         "seed=" + ",".join(map(str, range(a.seeds))), "scenario=robust",
         "scenario.train=" + ",".join(map(str, p["train"])),
         *([f"pso.particles={a.particles}"] if a.particles else []),
         *([f"pso.iterations={a.iterations}"] if a.iterations else []),
         "hydra/launcher=joblib", f"hydra.launcher.n_jobs={a.workers}", f"hydra.sweep.dir={a.sweep_dir}",
         "job.progress=false", "job.record=false"])


def recorded_jobs(jobs: list[Path], variants: list[str]) -> set[Path]:
    """One job per layout family whose held-out flights are recorded: the largest K, first variant, lowest seed."""
    best: dict[str, tuple] = {}
    for d in jobs:
        s = json.loads((d / "summary.json").read_text())
        v = s.get("variant")
        key = (-int(s.get("train_scenarios") or 1), variants.index(v) if v in variants else len(variants),
               int(s.get("seed", 0)), str(d))
        lay = str(s.get("layout"))
        if lay not in best or key < best[lay][0]:
            best[lay] = (key, d)
    return {d for _, d in best.values()}


def evaluate(p: dict, a) -> int:
    """Held-out evaluation of every complete job; returns the number of evaluate calls that failed."""
    from pso_payload.pipeline.jobdir import iter_jobs

    if not (ROOT / a.sweep_dir).is_dir():
        print(f"generalise pipeline: no sweep directory {a.sweep_dir}", file=sys.stderr)
        return 1
    jobs = [r.dir for r in iter_jobs([ROOT / a.sweep_dir]) if r.complete]
    if not jobs:
        print(f"generalise pipeline: no complete job under {a.sweep_dir}", file=sys.stderr)
        return 1
    rec = recorded_jobs(jobs, p["variants"])
    common = ["--scenarios", str(a.scenarios), *(["--force"] if a.force else [])]
    failed = 0
    plain = [str(d) for d in jobs if d not in rec]
    if plain:
        failed += run([sys.executable, "-m", "pso_payload.evaluate", *plain, *common], check=False) != 0
    failed += run([sys.executable, "-m", "pso_payload.evaluate", *map(str, sorted(rec)), *common, "--record"],
                  check=False) != 0
    return failed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variants", default=VARIANTS, help="comma-separated variants (default classic,cmaes)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1 per variant, family and K")
    ap.add_argument("--layouts", default="paper,static", help="comma-separated layout families")
    ap.add_argument("--train", default="1,8", help="comma-separated K (training scenarios per evaluation)")
    ap.add_argument("--scenarios", type=int, default=100, help="M held-out scenarios per job")
    ap.add_argument("--experiment", default="paper", help="experiment config (budget, settings) of the jobs")
    ap.add_argument("--particles", type=int, default=None, help="override pso.particles")
    ap.add_argument("--iterations", type=int, default=None, help="override pso.iterations")
    ap.add_argument("--workers", type=int, default=2, help="joblib workers")
    ap.add_argument("--sweep-dir", default="multirun/generalise", help="Hydra sweep directory")
    ap.add_argument("--out", default="reports/generalise", help="report directory")
    ap.add_argument("--skip-sweep", action="store_true", help="only evaluate and report existing jobs")
    ap.add_argument("--force", action="store_true", help="re-evaluate jobs whose evaluation already matches")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    if not 1 <= a.scenarios <= 10_000:
        ap.error(f"--scenarios must be in [1, 10000], got {a.scenarios}")
    p = plan(a)
    print_plan(p, a)
    if a.dry_run:
        return 0
    t0 = time.perf_counter()
    times = {}
    if not a.skip_sweep:
        sweep(p, a)
        times["sweep"] = time.perf_counter() - t0
    t = time.perf_counter()
    failed = evaluate(p, a)
    times["evaluation"] = time.perf_counter() - t
    t = time.perf_counter()
    code = run([sys.executable, "-m", "pso_payload.report.generalise", a.sweep_dir, "--out", a.out], check=False)
    times["report"] = time.perf_counter() - t
    total = time.perf_counter() - t0
    print("generalise pipeline: " + ", ".join(f"{k} {v / 60:.1f} min" for k, v in times.items())
          + f"; total {total / 60:.1f} min ({total:.0f} s) -> {a.out}/README.md"
          + (f"; {failed} evaluation call(s) failed (the report lists the jobs)" if failed else ""))
    return code or (1 if failed else 0)


if __name__ == "__main__":
    raise SystemExit(main())
