"""Reference optima report: ``python -m pso_payload.report.reference SWEEP_DIR ... --out reports/reference``.

From the jobs of the reference searches (the sweep directories; ``pipelines/reference.py`` runs DE and CMA-ES at
``--factor`` x the paper's 5,000 evaluations per layout, seed 0, default settings) and of the ``--also``
directories (other sweeps whose jobs used the default settings: only the optimiser, its budget and the seed
differ; collect.py), the best J per layout becomes ``best_known.json`` ({"command", "layouts": {layout: {"J",
"variant", "seed", "gains", "evaluations", "status", "min_clearance_m", "job", "git_commit", "config"}}}; config =
the job's resolved settings but its optimiser, budget and seed, so a report can check it solved the same problem
without the job's directory), which the paper
and budget reports read for the optimality gap and the success rate, and ``README.md`` says where each comes
from; ``sensitivity.csv`` and a README table give J and status with each best gain x 0.9 and x 1.1, flown with
the job's settings (sensitivity.py; ``--no-sensitivity`` skips it) (``--out`` is replaced whole, core/output.py). Exit status 2 if a directory does not exist, 1 if a layout has no complete job with the default settings.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from ..core.jobs import ReportInputError, job_summary
from ..core.lines import wrap_markdown
from ..core.output import atomic_dir
from ..core.tables import markdown
from ..core.templates import render
from . import sensitivity as sens
from .collect import best_runs

BEST_KNOWN = "best_known.json"
SENSITIVITY = "sensitivity.csv"


def sensitivities(best: dict) -> pd.DataFrame:
    """The sensitivity table (sensitivity.py) of every layout's best known gains, flown with its job's settings."""
    return pd.concat([sens.sensitivity(job_summary(Path(b["job"])), b["job"]) for _, b in sorted(best.items())],
                     ignore_index=True)


def write_report(out: Path, best: dict, command: str, minutes: float | None, factor: int, also: list[str],
                 notes: list[str], table: pd.DataFrame | None = None) -> None:
    """``out`` replaced by ``best_known.json``, ``README.md`` and, with ``table`` (:func:`sensitivities`),
    ``sensitivity.csv`` (``minutes``: the sweep's time, None if not run now)."""
    shown = sentences = None
    if table is not None:
        shown = markdown(sens.show(table))
        sentences = [sens.sentence(lay, t) for lay, t in table.groupby("layout", sort=False)]
    with atomic_dir(out) as tmp:
        (tmp / BEST_KNOWN).write_text(json.dumps({"command": command, "layouts": best}, indent=2, sort_keys=True)
                                      + "\n")
        if table is not None:
            table.to_csv(tmp / SENSITIVITY, index=False)
        (tmp / "README.md").write_text(wrap_markdown(render(
            __file__, "README.md.j2", command=command, factor=factor, also=also, best=sorted(best.items()),
            minutes=minutes, notes=notes, commits=sorted({str(b.get("git_commit")) for b in best.values()}),
            sensitivity=shown, sentences=sentences, csv=SENSITIVITY, factors=" and ".join(f"{f:g}" for f in sens.FACTORS),
            matters=f"{100 * sens.MATTERS:g}")))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.report.reference", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", metavar="SWEEP_DIR", help="sweep directories of the reference searches")
    ap.add_argument("--out", required=True, help="report directory, e.g. reports/reference")
    ap.add_argument("--layouts", default="paper,sparse,dense,static", help="comma-separated layouts (each needs a job)")
    ap.add_argument("--factor", type=int, default=20, help="the searches' budget in multiples of the paper's 5,000 "
                    "evaluations (for the README)")
    ap.add_argument("--also", action="append", default=[], metavar="SWEEP_DIR",
                    help="another sweep directory whose jobs with the default settings count too (repeatable)")
    ap.add_argument("--minutes", type=float, help="the searches' wall time [min] for the README (omit: the report is "
                    "rebuilt from existing jobs)")
    ap.add_argument("--command", help="the command line the README and best_known.json name (default: this one)")
    ap.add_argument("--no-sensitivity", action="store_true", help="do not fly the best gains with each gain x 0.9 "
                    "and x 1.1 (the sensitivity table; it needs each best job's resolved config)")
    a = ap.parse_args(argv)
    layouts = [x for x in a.layouts.split(",") if x]
    dirs = [Path(d) for d in [*a.dirs, *a.also]]
    gone = [str(d) for d in dirs if not d.is_dir()]
    if gone:
        print(f"pso_payload.report.reference: error: no such directory: {', '.join(gone)}", file=sys.stderr)
        return 2
    try:
        best, notes = best_runs(dirs, layouts)
        missing = [x for x in layouts if x not in best]
        if missing:
            print(f"pso_payload.report.reference: no complete job for layout(s) {missing}", file=sys.stderr)
            return 1
        table = None if a.no_sensitivity else sensitivities(best)
    except ReportInputError as exc:
        print(f"pso_payload.report.reference: error: {exc}", file=sys.stderr)
        return 2
    command = a.command or " ".join(["python -m pso_payload.report.reference",
                                     *(sys.argv[1:] if argv is None else argv)])
    write_report(Path(a.out), best, command, a.minutes, a.factor, a.also, notes, table)
    found = ", ".join(f"{k} J* = {v['J']:.1f}" for k, v in best.items())
    print(f"reference report: {found} -> {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
