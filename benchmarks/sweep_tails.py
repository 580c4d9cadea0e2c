"""How long each sweep of a study ran with a worker idle at its end, from the study's own output:

    python -m pso_payload.study NAME > study.log 2>&1
    python benchmarks/sweep_tails.py study.log

Per Hydra sweep (a ``Joblib.Parallel(...) is launching N jobs`` line): its jobs, the jobs that ended in this
output (``- done:`` lines; a resumed sweep runs only some), its span from launch to the last job's end, and its
tail: the time from the second-to-last job's end to the last one's, when at most one worker was busy. On 2
workers a long tail means that reordering the jobs (longest first) could save up to half of it. The times have
a 1 s resolution (the log's).
"""

from __future__ import annotations

import argparse
import datetime as dt
import re
import sys

STAMP = re.compile(r"^\[(\d{4}-\d{2}-\d{2} \d{2}:\d{2}:\d{2}),\d+\]")
LAUNCH = re.compile(r"is launching (\d+) jobs")


def sweeps(lines) -> list[dict]:
    """One dict per sweep of the log's lines: launch time, planned jobs, the end times of its finished jobs."""
    out = []
    for line in lines:
        m = STAMP.match(line)
        if not m:
            continue
        t = dt.datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S")
        launch = LAUNCH.search(line)
        if launch:
            out.append({"start": t, "jobs": int(launch.group(1)), "done": []})
        elif "- done:" in line and out:
            out[-1]["done"].append(t)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("log", help="a study's output (stdout and stderr)")
    a = ap.parse_args(argv)
    with open(a.log, encoding="utf-8", errors="replace") as f:
        found = sweeps(f)
    if not found:
        print(f"{a.log}: no sweep (no 'is launching N jobs' line)", file=sys.stderr)
        return 1
    print("| sweep | jobs | ended here | span [min] | tail, one worker idle [min] |")
    print("|---|---|---|---|---|")
    for k, s in enumerate(found, 1):
        d = sorted(s["done"])
        span = (d[-1] - s["start"]).total_seconds() / 60 if d else float("nan")
        tail = (d[-1] - d[-2]).total_seconds() / 60 if len(d) > 1 else float("nan")
        print(f"| {k} | {s['jobs']} | {len(d)} | {span:.1f} | {tail:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
