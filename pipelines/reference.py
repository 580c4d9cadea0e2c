"""Reference optima: a best-known J for every layout from a search at 20x the paper's budget, then reports/reference/.

    python pipelines/reference.py [--layouts paper,sparse,dense,static] [--factor 20] [--workers 2]
                                  [--sweep-dir multirun/reference] [--out reports/reference] [--skip-sweep]

Two long searches per layout with the default (safety-aware) settings, seed 0, each of ``--factor``
x 5,000 evaluations: DE with a population of 100 for 1,000 generations, and CMA-ES with BIPOP
restarts (popsize 50 for 2,000 generations' worth of evaluations). The best J of either, per layout,
becomes ``reports/reference/best_known.json`` ({layout: {"J", "variant", "seed", "gains", "job"}}
plus the command and code version), which the paper and budget reports read for the optimality gap
and the success rate (a run within 0.1 % of the best known J). A report that finds a run better
than the reference says so and uses that run's J instead. Resumable like every sweep.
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


def best_known(sweep_dir: Path, layouts: list[str]) -> dict:
    """The best complete job per layout under ``sweep_dir`` (summary.json files only)."""
    best: dict[str, dict] = {}
    for p in sorted(sweep_dir.rglob("summary.json")):
        s = json.loads(p.read_text())
        if not isinstance(s, dict) or s.get("complete") is not True or s.get("layout") not in layouts:
            continue
        J = s.get("objective", s.get("J"))
        if J is None:
            continue
        cur = best.get(s["layout"])
        if cur is None or J < cur["J"]:
            best[s["layout"]] = {"J": float(J), "variant": s["variant"], "seed": s["seed"], "gains": s["gains"],
                                 "evaluations": s.get("evaluations"), "status": s.get("status"),
                                 "min_clearance_m": s.get("min_clearance_m"), "job": _rel(p.parent),
                                 "git_commit": s.get("git_commit")}
    return best


def _rel(p: Path) -> str:
    try:
        return str(p.resolve().relative_to(ROOT))
    except ValueError:
        return str(p)


def write_report(out: Path, best: dict, command: str, minutes: float, factor: int) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "best_known.json").write_text(json.dumps({"command": command, "layouts": best}, indent=2,
                                                   sort_keys=True) + "\n")
    lines = ["# Reference optima (best known J per layout)", "",
             f"Built by `{command}`: per layout, DE (population 100) and CMA-ES (BIPOP restarts) at "
             f"{factor} x the paper's 5,000 evaluations each, seed 0, default settings; the best of the two is the "
             "layout's best known J. The paper and budget reports measure every run against it "
             "(`best_known.json`).", "",
             "| layout | best known J [m s^2] | found by | evaluations | status | min clearance [m] |",
             "|---|---|---|---|---|---|"]
    for lay, b in best.items():
        lines.append(f"| {lay} | {b['J']:.1f} | {b['variant']} seed {b['seed']} | {b['evaluations']} | {b['status']} "
                     f"| {b['min_clearance_m']:.3g} |")
    commits = sorted({str(b.get('git_commit')) for b in best.values()})
    lines += ["", f"Jobs from commit(s) {', '.join(commits)}; the sweep took {minutes:.1f} min.", ""]
    (out / "README.md").write_text("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--layouts", default="paper,sparse,dense,static")
    ap.add_argument("--factor", type=int, default=20, help="budget in multiples of the paper's 5,000 evaluations")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sweep-dir", default="multirun/reference", help="sweep root (relative to the repository)")
    ap.add_argument("--out", default="reports/reference")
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
    best = best_known(ROOT / a.sweep_dir, layouts)  # an absolute --sweep-dir stays absolute
    missing = [x for x in layouts if x not in best]
    if missing:
        print(f"reference pipeline: no complete job for layout(s) {missing}", file=sys.stderr)
        return 1
    command = " ".join(["python pipelines/reference.py", *(sys.argv[1:] if argv is None else argv)])
    write_report(ROOT / a.out, best, command, (time.perf_counter() - t0) / 60, a.factor)
    found = ", ".join(f"{k} J* = {v['J']:.1f}" for k, v in best.items())
    print(f"reference pipeline: {found} -> {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
