"""Reference optima: a best-known J for every layout from a search at 20x the paper's budget, then reports/reference/.

    python pipelines/reference.py [--layouts paper,sparse,dense,static] [--factor 20] [--workers 2]
                                  [--sweep-dir multirun/reference] [--out reports/reference]
                                  [--also SWEEP_DIR ...] [--skip-sweep]

Two long searches per layout with the default (safety-aware) settings, seed 0, each of ``--factor``
x 5,000 evaluations: DE with a population of 100 for 1,000 generations, and CMA-ES with BIPOP
restarts (popsize 50 for 2,000 generations' worth of evaluations). The best J of either, per layout,
becomes ``reports/reference/best_known.json`` ({layout: {"J", "variant", "seed", "gains", "job"}}
plus the command and code version), which the paper and budget reports read for the optimality gap
and the success rate (a run within 0.1 % of the best known J). A report that finds a run better
than the reference says so and uses that run's J instead. ``--also DIR`` adds the jobs of other
sweeps (e.g. the leader-limit study's DE runs) that used the default settings (only the optimiser,
its budget and the seed differ; checked against the composed default config, manifests verified).
Resumable like every sweep.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER_BUDGET = 5000
SEARCHES = {  # variant -> (particles, extra overrides)
    "de": (100, []),
    "cmaes": (50, ["variant.restarts=9", "variant.restart_mode=bipop"]),
}


def run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


# what a search may change and still count for the layout's best known J under the default settings
SEARCH_KEYS = ("variant", "pso", "seed")


def default_settings(layout: str) -> dict:
    """The resolved default config of ``layout`` without the search's own keys (:data:`SEARCH_KEYS`)."""
    from pso_payload.pipeline.config import compose, resolved_config

    return {k: v for k, v in resolved_config(compose([f"layout={layout}"])).items() if k not in SEARCH_KEYS}


def best_known(sweep_dirs: list[Path], layouts: list[str]) -> tuple[dict, list[str]]:
    """The best complete, intact job per layout under ``sweep_dirs`` whose settings are the defaults.

    Only the optimiser, its budget and the seed may differ from the layout's default config; other
    jobs are skipped and named in the returned notes (one line per directory and reason)."""
    from pso_payload.pipeline.jobdir import iter_jobs

    best: dict[str, dict] = {}
    defaults = {lay: default_settings(lay) for lay in layouts}
    skipped: dict[tuple[str, str], int] = {}
    for job, s in ((r.dir, r.summary.to_dict()) for r in iter_jobs(sweep_dirs) if r.complete):
        J = s.get("objective", s.get("J"))
        if s.get("layout") not in layouts or J is None:
            continue
        cfg = {k: v for k, v in (s.get("config") or {}).items() if k not in SEARCH_KEYS}
        if cfg != defaults[s["layout"]]:
            key = (_rel(job.parent), "settings other than the defaults")
            skipped[key] = skipped.get(key, 0) + 1
            continue
        cur = best.get(s["layout"])
        if cur is None or J < cur["J"]:
            best[s["layout"]] = {"J": float(J), "variant": s["variant"], "seed": s["seed"], "gains": s["gains"],
                                 "evaluations": s.get("evaluations"), "status": s.get("status"),
                                 "min_clearance_m": s.get("min_clearance_m"), "job": _rel(job),
                                 "git_commit": s.get("git_commit")}
    return best, [f"{n} job(s) under {d} not used: {why}" for (d, why), n in sorted(skipped.items())]


def _rel(p: Path) -> str:
    try:
        return str(p.resolve().relative_to(ROOT))
    except ValueError:
        return str(p)


def write_report(out: Path, best: dict, command: str, minutes: float | None, factor: int, also: list[str],
                 notes: list[str]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "best_known.json").write_text(json.dumps({"command": command, "layouts": best}, indent=2,
                                                   sort_keys=True) + "\n")
    lines = ["# Reference optima (best known J per layout)", "",
             f"Built by `{command}`: per layout, DE (population 100) and CMA-ES (BIPOP restarts) at "
             f"{factor} x the paper's 5,000 evaluations each, seed 0, default settings; the best of the two is the "
             "layout's best known J" + (f", unless a job with the same default settings under {', '.join(also)} "
                                        "(`--also`) is lower" if also else "") +
             ". It is a best *known* J, not a proven optimum: the paper and budget reports measure every run "
             "against it (`best_known.json`) and use a run of theirs instead when it is lower.", "",
             "| layout | best known J [m s^2] | found by | evaluations | status | min clearance [m] | job |",
             "|---|---|---|---|---|---|---|"]
    for lay, b in sorted(best.items()):
        lines.append(f"| {lay} | {b['J']:.1f} | {b['variant']} seed {b['seed']} | {b['evaluations']} | {b['status']} "
                     f"| {b['min_clearance_m']:.3g} | `{b['job']}` |")
    commits = sorted({str(b.get('git_commit')) for b in best.values()})
    took = f"; the sweep took {minutes:.1f} min" if minutes is not None else " (report rebuilt with --skip-sweep)"
    lines += ["", f"Jobs from commit(s) {', '.join(commits)}{took}.", ""] + [f"* {n}" for n in notes] + \
             ([""] if notes else [])
    (out / "README.md").write_text("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--layouts", default="paper,sparse,dense,static")
    ap.add_argument("--factor", type=int, default=20, help="budget in multiples of the paper's 5,000 evaluations")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sweep-dir", default="multirun/reference", help="sweep root (relative to the repository)")
    ap.add_argument("--out", default="reports/reference")
    ap.add_argument("--also", action="append", default=[], metavar="SWEEP_DIR",
                    help="another sweep directory whose jobs with the default settings count too (repeatable), "
                         "e.g. multirun/leader_limits_feedback")
    ap.add_argument("--skip-sweep", action="store_true")
    a = ap.parse_args(argv)
    layouts = [x for x in a.layouts.split(",") if x]
    t0 = time.perf_counter()
    if not a.skip_sweep:
        for variant, (particles, extra) in SEARCHES.items():
            iterations = a.factor * PAPER_BUDGET // particles
            run([sys.executable, "-m", "pso_payload.run", "-m", f"variant={variant}", "layout=" + ",".join(layouts),
                 "seed=0", f"pso.particles={particles}", f"pso.iterations={iterations}", *extra, "job.record=false",
                 "job.progress=false", "hydra/launcher=joblib", f"hydra.launcher.n_jobs={a.workers}",
                 f"hydra.sweep.dir={a.sweep_dir}/{variant}"])
    dirs = [ROOT / d for d in [a.sweep_dir, *a.also]]  # an absolute directory stays absolute
    gone = [str(d) for d in dirs if not d.is_dir()]
    if gone:
        print(f"reference pipeline: no such directory: {', '.join(gone)}", file=sys.stderr)
        return 2
    best, notes = best_known(dirs, layouts)
    missing = [x for x in layouts if x not in best]
    if missing:
        print(f"reference pipeline: no complete job for layout(s) {missing}", file=sys.stderr)
        return 1
    command = " ".join(["python pipelines/reference.py", *(sys.argv[1:] if argv is None else argv)])
    write_report(ROOT / a.out, best, command, None if a.skip_sweep else (time.perf_counter() - t0) / 60, a.factor,
                 a.also, notes)
    found = ", ".join(f"{k} J* = {v['J']:.1f}" for k, v in best.items())
    print(f"reference pipeline: {found} -> {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
