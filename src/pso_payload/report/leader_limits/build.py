"""Leader-limit study report: ``python -m pso_payload.report.leader_limits SWEEP_DIR --out reports/leader_limits``.

From the jobs' summary.json files (and the speed limit or planner feedback each was launched with): per leader
speed limit ``planner.v_max`` (DE on `paper`, ``pipelines/leader_limits.py`` runs the sweep) the best J, the J of
the ideal straight flight at the limits (the speed floor) and its share of J, the optimum's swing, clearance,
settling time and statuses (``leader_limits.csv``); and, from the planner-feedback sweep (``--feedback DIR``,
default ``<SWEEP_DIR>_feedback`` if it exists), J per evaluation point and seed (``planner_feedback.csv``).
``README.md`` says both (``--out`` is replaced whole, core/output.py). Exit status 1 if the speed-limit sweep
has no complete job, 2 if a directory is missing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.jobs import ReportInputError
from ..core.output import atomic_dir
from ..core.templates import render
from .collect import feedback_rows, limit_rows

SWING_TOLERATED = 0.7  # the default sim.swing_limit [rad]


def limits_facts(df: pd.DataFrame) -> dict:
    """The speed-limit table (medians over seeds per v_max) and the sentence's numbers."""
    g = df.groupby("v_max")
    limits = [{"v": f"{v:g}", "J": sub.J.median(), "J_floor": sub.J_floor.median(),
               "floor_share": sub.floor_share.median(), "swing": sub.max_swing_deg.median(),
               "clearance": sub.min_clearance_m.median(), "settling": sub.settling_time_s.median(),
               "statuses": ", ".join(f"{k} {n}" for k, n in sub.status.value_counts().items())} for v, sub in g]
    share, swing = g.floor_share.median(), g.max_swing_deg.median()
    within = [v for v in share.index if swing[v] <= np.degrees(SWING_TOLERATED)]
    return {"limits": limits, "share_first": share.iloc[0], "v_first": f"{share.index[0]:g}",
            "share_last": share.iloc[-1], "v_last": f"{share.index[-1]:g}",
            "fastest": f"{max(within):g}" if within else None, "tolerated": f"{np.degrees(SWING_TOLERATED):.0f}"}


def feedback_facts(fb: pd.DataFrame) -> dict:
    """The planner-feedback table rows and the medians of J per evaluation point (None unless both ran)."""
    rows = [f"| {r.feedback} | {r.seed} | {r.J:.0f} | {r.status} | {r.min_clearance_m:.3g} | {r.max_swing_deg:.1f} | "
            f"{r.settling_time_s:.1f} |" for r in fb.sort_values(["feedback", "seed"]).itertuples()]
    med = fb.groupby("feedback").J.median()
    both = {"leader", "vehicle"} <= set(med.index)
    return {"feedback": rows, "median": {"vehicle": med["vehicle"], "leader": med["leader"], "change": 100 * (
        med["vehicle"] - med["leader"]) / med["leader"]} if both else None}


def report(out: Path, data: list[dict], command: str, feedback: list[dict]) -> None:
    """``out`` replaced by ``leader_limits.csv``, ``planner_feedback.csv`` (if any feedback job) and ``README.md``."""
    df = pd.DataFrame(data)
    fb = {"feedback": [], "median": None}
    with atomic_dir(out) as tmp:
        df.to_csv(tmp / "leader_limits.csv", index=False)
        if feedback:
            frame = pd.DataFrame(feedback)
            frame.to_csv(tmp / "planner_feedback.csv", index=False)
            fb = feedback_facts(frame)
        (tmp / "README.md").write_text(render(__file__, "README.md.j2", command=command, **limits_facts(df), **fb))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.report.leader_limits",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep", metavar="SWEEP_DIR", help="the speed-limit sweep (planner.v_max x seed)")
    ap.add_argument("--out", required=True, help="report directory, e.g. reports/leader_limits")
    ap.add_argument("--feedback", metavar="DIR", help="the planner-feedback sweep (default: SWEEP_DIR_feedback, "
                    "if it exists)")
    ap.add_argument("--command", help="the command line the README names (default: this one)")
    a = ap.parse_args(argv)
    sweep = Path(a.sweep)
    fb_dir = Path(a.feedback) if a.feedback else sweep.parent / f"{sweep.name}_feedback"
    try:
        data = limit_rows(sweep)
        feedback = feedback_rows(fb_dir) if a.feedback or fb_dir.is_dir() else []
    except ReportInputError as exc:
        print(f"pso_payload.report.leader_limits: error: {exc}", file=sys.stderr)
        return 2
    if not data:
        print(f"pso_payload.report.leader_limits: no complete job under {sweep}", file=sys.stderr)
        return 1
    command = a.command or " ".join(["python -m pso_payload.report.leader_limits",
                                     *(sys.argv[1:] if argv is None else argv)])
    report(Path(a.out), data, command, feedback)
    print(f"leader-limit report: {len(data)} jobs -> {a.out}/README.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
