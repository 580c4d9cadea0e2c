"""Byte identity of the reports: rebuild every report of a baseline with this tree's code and compare.

    PYTHONPATH=src python benchmarks/report_identity.py [--baseline /work/baseline] [--work DIR]

The baseline holds jobs and the reports the old code made from them (``<baseline>/multirun/<study>``,
``<baseline>/reports/<study>``: quick, paper, budget, generalise from ``python -m pso_payload.report...``;
reference and leader_limits from the pipeline scripts). Each report is rebuilt from the same jobs with the same
arguments (the command a README names is read back from it) into ``--work`` and compared file by file: every
file must be identical byte for byte, except the line of PROVENANCE.md that names the report code's commit.
Exit status 0 if every report is identical, 1 otherwise (the differing files are printed).
"""

from __future__ import annotations

import argparse
import csv
import filecmp
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def built_by(readme: Path) -> str:
    """The command a report's README says built it."""
    return re.search(r"[Bb]uilt by `([^`]*)`", readme.read_text()).group(1)


def option(command: str, name: str) -> str:
    return re.search(rf"{name} (\S+)", command).group(1)


def commands(b: Path, work: Path) -> dict[str, list[str]]:
    """The CLI call that rebuilds each baseline report into ``work``."""
    r, m = b / "reports", b / "multirun"
    ref = option(built_by(r / "reference" / "README.md"), "--layouts"), option(built_by(r / "reference" / "README.md"),
                                                                            "--factor")
    took = re.search(r"the sweep took ([0-9.]+) min", (r / "reference" / "README.md").read_text())
    with open(r / "budget" / "budget_results.csv") as f:
        budget = {row["evaluations"] for row in csv.DictReader(f)}
    return {
        "quick": ["pso_payload.report", str(m / "quick")],
        "paper": ["pso_payload.report", *built_by(r / "paper" / "README.md").split()[3:]],
        "budget": ["pso_payload.report.budget", *built_by(r / "budget" / "README.md").split()[3:-2],
                   "--budgets", ",".join(sorted(set(budget), key=int)),
                   "--best-known", str(r / "reference" / "best_known.json")],
        "generalise": ["pso_payload.report.generalise", *built_by(r / "generalise" / "README.md").split()[3:-2]],
        "reference": ["pso_payload.report.reference", str(m / "reference"), "--layouts", ref[0], "--factor", ref[1],
                      *(["--minutes", took.group(1)] if took else []),
                      "--command", built_by(r / "reference" / "README.md")],
        "leader_limits": ["pso_payload.report.leader_limits", str(m / "leader_limits"),
                          "--command", built_by(r / "leader_limits" / "README.md")],
    }


def differences(old: Path, new: Path) -> list[str]:
    """Files that differ (or exist on one side only) between two report directories."""
    out = []
    cmp = filecmp.dircmp(old, new)
    out += [f"only in the baseline: {n}" for n in cmp.left_only] + [f"only in the rebuild: {n}" for n in cmp.right_only]
    for name in sorted(cmp.common_files):
        a, b = (old / name).read_bytes(), (new / name).read_bytes()
        if name == "PROVENANCE.md":  # the report code's commit is the one line allowed to differ
            a, b = (re.sub(rb"Report code: .*", b"", x) for x in (a, b))
        if a != b:
            out.append(f"differs: {name}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default="/work/baseline", type=Path)
    ap.add_argument("--work", type=Path, help="where to rebuild (default: a temporary directory)")
    a = ap.parse_args(argv)
    work = a.work or Path(tempfile.mkdtemp(prefix="report-identity-"))
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    bad = 0
    for name, cmd in commands(a.baseline, work).items():
        out = work / name / name  # alone in its parent: no reference/best_known.json next to it
        p = subprocess.run([sys.executable, "-m", *cmd, "--out", str(out)], env=env, capture_output=True, text=True)
        diff = differences(a.baseline / "reports" / name, out) if p.returncode == 0 else [p.stderr[-2000:]]
        files = len(list((a.baseline / "reports" / name).iterdir()))
        print(f"{name}: " + ("identical" if not diff else "DIFFERS") + f" ({files} files)")
        for d in diff:
            print(f"  {d}")
        bad += bool(diff)
    print(f"rebuilt into {work}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
