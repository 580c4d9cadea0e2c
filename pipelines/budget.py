"""Budget study pipeline: every optimiser at 500 to 20,000 evaluations on `paper` and `static`, then reports/budget/.

    python pipelines/budget.py [--seeds 10] [--layouts paper,static] [--budgets 500,1000,2000,5000,10000,20000]
                               [--particles 50] [--variants classic,tviw,sapso,de,cmaes,random,lhs,ngopt]
                               [--experiment paper] [--workers 2] [--sweep-dir multirun/budget]
                               [--out reports/budget] [--best-known FILE] [--paper-budget 5000]
                               [--report-budgets B,...] [--reuse SWEEP_DIR ...] [--skip-sweep] [--dry-run]

Hydra sweeps of ``python -m pso_payload.run`` (``experiment=paper`` settings, joblib launcher,
``job.record=false``: the study needs no recording), one job directory per override set:

1. ``<sweep-dir>/prefix``: the variants whose run does not depend on the total budget
   (``Entry.budget_prefix``: classic, SAPSO, DE, CMA-ES, random search) once, at the largest
   budget; the report reads the smaller budgets off their convergence history (bitwise the
   shorter runs, tests/optim/test_prefix.py);
2. ``<sweep-dir>/budgets``: PSO-TVIW and LHS at every budget (``pso.iterations`` swept);
3. ``<sweep-dir>/ngopt``: NGOpt at every budget where its choice runs with the installed
   nevergrad/numpy (``optim.ngopt.choice_for``; with nevergrad 1.0.12 and numpy 2.4: 5,000,
   10,000, 20,000 at 50 particles); skipped if nevergrad is not installed;

``--reuse DIR`` (repeatable, e.g. the paper pipeline's ``multirun/paper/paper`` and
``multirun/paper/others``): a planned job for which DIR holds a complete, intact job (manifest
checked) with the same ``config_hash`` (the same settings, variant, layout, seed and budget; only
``job.*`` output switches may differ) is not run again; the report reads that job instead. Jobs
there that the study did not plan (other seeds, layouts, budgets) are not used.

then ``python -m pso_payload.report.budget <the sweeps> [reused jobs] --out reports/budget --budgets
<--report-budgets>``. ``--report-budgets`` (default: ``--budgets``) may name budgets that only the
prefix variants give (they are read off their longest job), e.g. 10,000 when TVIW, LHS and NGOpt
ran at 20,000 but not 10,000; the report lists the budgets a variant has no run at. A budget is
``particles x iterations``, so every budget must be a multiple of ``--particles``. Resumable:
rerunning skips every complete job of the same config (more seeds run only the new ones). The
cost in evaluations is printed first (``--dry-run``: only that).
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import time
from pathlib import Path

from pso_payload.optim.base import Budget
from pso_payload.pipeline.jobdir import iter_jobs
from pso_payload.optim.registry import entry
from pso_payload.sim.settings import GAIN_NAMES

ROOT = Path(__file__).resolve().parents[1]

VARIANTS = "classic,tviw,sapso,de,cmaes,random,lhs,ngopt"
BUDGETS = "500,1000,2000,5000,10000,20000"


def run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


def overrides(a, variant: str, layout: str, seed: int, iterations: int) -> list[str]:
    """The task overrides of one planned job (what its config_hash depends on)."""
    return [f"experiment={a.experiment}", f"variant={variant}", f"layout={layout}", f"seed={seed}",
            f"pso.particles={a.particles}", f"pso.iterations={iterations}"]


def reusable(dirs: list[str]) -> dict[str, Path]:
    """config_hash -> job directory, for every complete and intact job (manifest checked) under ``dirs``."""
    try:
        jobs = [(r.dir, r.summary.to_dict()) for r in iter_jobs([ROOT / d for d in dirs]) if r.complete]  # an absolute directory stays absolute
    except FileNotFoundError as exc:
        raise SystemExit(f"budget pipeline: --reuse: {exc}") from None
    found: dict[str, Path] = {}
    for job, s in jobs:
        if isinstance(s.get("config_hash"), str):
            found.setdefault(s["config_hash"], job)
    return found


def split_reused(sweeps, layouts, seeds, a, index: dict[str, Path]):
    """(sweep name -> [(variants, layouts, seeds, iterations)] still to run, reused job directories).

    A job whose config_hash ``index`` holds is dropped from the plan; what is left is regrouped into
    Hydra sweeps (products of variants x layouts x seeds x iterations)."""
    from pso_payload.pipeline.config import compose, config_hash

    todo, reused = {}, []
    for name, (vs, iters) in sweeps.items():
        groups: dict[tuple, list] = {}
        for v in vs:
            for k in iters:
                left = {}
                for lay in layouts:
                    for s in range(seeds):
                        h = config_hash(compose(overrides(a, v, lay, s, k))) if index else None
                        if h in index:
                            reused.append(index[h])
                        else:
                            left.setdefault(lay, []).append(s)
                by_seeds = {}
                for lay, ss in left.items():
                    by_seeds.setdefault(tuple(ss), []).append(lay)
                for ss, lays in by_seeds.items():
                    groups.setdefault((v, tuple(lays), ss), []).append(k)
        merged: dict[tuple, list] = {}
        for (v, lays, ss), ks in groups.items():
            merged.setdefault((lays, ss, tuple(ks)), []).append(v)
        todo[name] = [(vs_, list(lays), list(ss), list(ks)) for (lays, ss, ks), vs_ in merged.items()]
    return todo, sorted(set(reused))


def sweep(sweep_dir: str, variants: list[str], layouts: list[str], seeds: list[int], iterations: list[int], a) -> None:
    run([sys.executable, "-m", "pso_payload.run", "-m", f"experiment={a.experiment}", "variant=" + ",".join(variants),
         "layout=" + ",".join(layouts), "seed=" + ",".join(map(str, seeds)), f"pso.particles={a.particles}",
         "pso.iterations=" + ",".join(map(str, iterations)), "hydra/launcher=joblib",
         f"hydra.launcher.n_jobs={a.workers}", f"hydra.sweep.dir={sweep_dir}", "job.progress=false",
         "job.record=false"])


def plan(a) -> tuple[dict[str, tuple[list[str], list[int]]], list[str]]:
    """Sweep name -> (variants, iterations), and notes on what was left out."""
    variants = [v for v in a.variants.split(",") if v]
    for v in variants:
        entry(v)  # ValueError naming the allowed variants
    iters = [b // a.particles for b in a.budgets]
    prefix = [v for v in variants if entry(v).budget_prefix]
    per_budget = [v for v in variants if not entry(v).budget_prefix and v != "ngopt"]
    sweeps, notes = {}, []
    if prefix:
        sweeps["prefix"] = (prefix, [max(iters)])
    if per_budget:
        sweeps["budgets"] = (per_budget, iters)
    if "ngopt" in variants:
        if importlib.util.find_spec("nevergrad") is None:
            notes.append("ngopt left out: nevergrad is not installed (pip install 'pso-payload[nevergrad]')")
        else:
            from pso_payload.optim.ngopt import choice_for

            ok = []
            for k in iters:
                choice, reason = choice_for(len(GAIN_NAMES), Budget(a.particles, k))
                if reason:
                    notes.append(f"ngopt left out at {a.particles * k} evaluations: NGOpt chooses {choice!r}, which "
                                 "fails with this nevergrad/numpy (docs/model.md §7)")
                else:
                    ok.append(k)
            if ok:
                sweeps["ngopt"] = (["ngopt"], ok)
    return sweeps, notes


def cost(todo, particles) -> int:
    return sum(len(vs) * sum(ks) * particles * len(lays) * len(ss)
               for groups in todo.values() for vs, lays, ss, ks in groups)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1 on every layout")
    ap.add_argument("--layouts", default="paper,static",
                    help="comma-separated layouts (static: the multimodal one whose tuned flights settle; on dense "
                         "none settles within the 60 s horizon and J's numerical error is ~19 %%: reports/paper)")
    ap.add_argument("--budgets", default=BUDGETS, help="comma-separated evaluation budgets")
    ap.add_argument("--particles", type=int, default=50, help="batch size (pso.particles); budgets are multiples")
    ap.add_argument("--variants", default=VARIANTS, help="comma-separated variants")
    ap.add_argument("--experiment", default="paper", help="experiment config whose settings the jobs use")
    ap.add_argument("--workers", type=int, default=2, help="joblib workers")
    ap.add_argument("--sweep-dir", default="multirun/budget", help="root of the sweep directories")
    ap.add_argument("--out", default="reports/budget", help="report directory")
    ap.add_argument("--best-known", help="JSON file {layout: best known J} for the success criterion")
    ap.add_argument("--report-budgets", help="comma-separated budgets the report reads (default: --budgets); "
                    "the prefix variants give every one up to the largest of --budgets")
    ap.add_argument("--paper-budget", type=int, default=5000, help="the README picks an optimiser at this and 4x it")
    ap.add_argument("--reuse", action="append", default=[], metavar="SWEEP_DIR",
                    help="sweep directory whose complete jobs of identical config are used instead of running them "
                         "again (repeatable), e.g. multirun/paper/paper")
    ap.add_argument("--skip-sweep", action="store_true", help="only rebuild the report from existing jobs")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    a.budgets = sorted({int(b) for b in a.budgets.split(",") if b})
    a.report_budgets = sorted({int(b) for b in a.report_budgets.split(",") if b}) if a.report_budgets else a.budgets
    bad = [b for b in a.budgets + a.report_budgets if b < a.particles or b % a.particles]
    if bad or a.seeds < 1:
        ap.error(f"--budgets and --report-budgets must be multiples of --particles={a.particles} (got {bad}) and "
                 "--seeds >= 1")
    layouts = [x for x in a.layouts.split(",") if x]
    sweeps, notes = plan(a)
    todo, reused = split_reused(sweeps, layouts, a.seeds, a, reusable(a.reuse) if a.reuse else {})
    for name, groups in todo.items():
        for vs, lays, ss, ks in groups:
            print(f"sweep {name}: {','.join(vs)} x iterations {','.join(map(str, ks))} x layout(s) {','.join(lays)} "
                  f"x {len(ss)} seed(s) = {len(vs) * len(ks) * len(lays) * len(ss)} jobs")
    if a.reuse:
        print(f"reused: {len(reused)} complete jobs of identical config from {', '.join(a.reuse)}")
    for n in notes:
        print("note:", n)
    total = cost(todo, a.particles)
    print(f"budget study: {total:,} evaluations (closed-loop flights) in the optimisers, plus one re-flight per job")
    if a.dry_run:
        return 0
    t0 = time.perf_counter()
    dirs = [f"{a.sweep_dir}/{name}" for name in sweeps]
    if not a.skip_sweep:
        for name, groups in todo.items():
            for vs, lays, ss, ks in groups:
                sweep(f"{a.sweep_dir}/{name}", vs, lays, ss, ks, a)
    dirs = [d for d in dirs if (ROOT / d).is_dir()] + [str(j) for j in reused]
    if not dirs:
        print(f"budget pipeline: no sweep directory under {a.sweep_dir}", file=sys.stderr)
        return 2
    t1 = time.perf_counter()
    run([sys.executable, "-m", "pso_payload.report.budget", *dirs, "--out", a.out,
         "--budgets", ",".join(map(str, a.report_budgets)), "--paper-budget", str(a.paper_budget),
         *(["--best-known", a.best_known] if a.best_known else [])])
    t2 = time.perf_counter()
    print(f"budget pipeline: sweeps {(t1 - t0) / 60:.1f} min, report {t2 - t1:.0f} s -> {a.out}/README.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
