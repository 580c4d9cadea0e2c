"""Budget study pipeline: every optimiser at 500 to 20,000 evaluations on `paper` and `static`, then reports/budget/.

    python pipelines/budget.py [--seeds 10] [--layouts paper,static] [--budgets 500,1000,2000,5000,10000,20000]
                               [--particles 50] [--variants classic,tviw,sapso,de,cmaes,random,lhs,ngopt]
                               [--experiment paper] [--workers 2] [--sweep-dir multirun/budget]
                               [--out reports/budget] [--best-known FILE] [--paper-budget 5000]
                               [--report-budgets B,...] [--reuse SWEEP_DIR ...] [--skip-sweep] [--dry-run]

The budget study (``conf/study/budget.yaml``, ``python -m pso_payload.study budget``): the variants
whose run does not depend on the total budget once at the largest budget into ``<sweep-dir>/prefix``
(the report reads the smaller budgets off their convergence history), PSO-TVIW and LHS at every budget
into ``<sweep-dir>/budgets``, NGOpt where its choice runs into ``<sweep-dir>/ngopt``; ``experiment=paper``
settings, ``job.record=false``, joblib; then ``python -m pso_payload.report.budget``. ``--reuse DIR``: a
planned job whose identical job (same config hash, intact manifest) is in DIR is read, not run again.
A budget is ``particles x iterations``, so budgets must be multiples of ``--particles``. The plan and its
cost are printed first (``--dry-run``: only that). Resumable.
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
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1 on every layout")
    ap.add_argument("--layouts", default="paper,static", help="comma-separated layouts")
    ap.add_argument("--budgets", default="500,1000,2000,5000,10000,20000", help="comma-separated evaluation budgets")
    ap.add_argument("--particles", type=int, default=50, help="batch size (budget.particles); budgets are multiples")
    ap.add_argument("--variants", default="classic,tviw,sapso,de,cmaes,random,lhs,ngopt", help="comma-separated")
    ap.add_argument("--experiment", default="paper", help="experiment config whose settings the jobs use")
    ap.add_argument("--workers", type=int, default=2, help="joblib workers")
    ap.add_argument("--sweep-dir", default="multirun/budget", help="root of the sweep directories")
    ap.add_argument("--out", default="reports/budget", help="report directory")
    ap.add_argument("--best-known", help="JSON file {layout: best known J} for the success criterion")
    ap.add_argument("--report-budgets", help="comma-separated budgets the report reads (default: --budgets)")
    ap.add_argument("--paper-budget", type=int, default=5000, help="the README picks an optimiser at this and 4x it")
    ap.add_argument("--reuse", action="append", default=[], metavar="SWEEP_DIR",
                    help="sweep directory whose complete jobs of identical config are used instead of running them "
                         "again (repeatable), e.g. multirun/paper/paper")
    ap.add_argument("--skip-sweep", action="store_true", help="only rebuild the report from existing jobs")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    a = ap.parse_args(argv)
    budgets = sorted({int(b) for b in a.budgets.split(",") if b})
    settings = [("seeds", a.seeds), ("layouts", _list(a.layouts)), ("budgets", budgets), ("particles", a.particles),
                ("variants", _list(a.variants)), ("experiment", a.experiment), ("workers", a.workers),
                ("sweep_dir", a.sweep_dir), ("out", a.out), ("best_known", a.best_known),
                ("paper_budget", a.paper_budget)]
    if a.report_budgets:
        settings.append(("report_budgets", sorted({int(b) for b in a.report_budgets.split(",") if b})))
    return script("budget", ROOT, settings, " ".join(["python pipelines/budget.py", *argv]), a.reuse, a.skip_sweep,
                  a.dry_run)


def _list(text: str) -> list[str]:
    return [x for x in text.split(",") if x]


if __name__ == "__main__":
    raise SystemExit(main())
