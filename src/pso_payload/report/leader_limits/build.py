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
from ..core.stats import top_tied, wilson
from ..core.tables import rate_pct
from ..core.output import atomic_dir
from ..core.templates import render
from .collect import feedback_rows, limit_rows

SWING_TOLERATED = 0.7  # the default sim.swing_limit [rad]


def _names(xs) -> str:
    xs = list(xs)
    return xs[0] if len(xs) == 1 else ", ".join(xs[:-1]) + " and " + xs[-1]


def limits_facts(df: pd.DataFrame) -> dict:
    """The speed-limit table (medians over seeds per v_max), the sentences' numbers and the Findings.

    Delivered: the job's final flight ``reached`` (its 1 ms status ``status_fine_step`` where recorded, else
    ``status``), counted per v_max with a 95 % Wilson interval over its seeds (n is small: every sentence says it)."""
    g = df.groupby("v_max")
    limits = []
    for v, sub in g:
        k, n = int((sub.counted_status == "reached").sum()), len(sub)
        lo, hi = wilson(k, n)
        limits.append({"v": f"{v:g}", "J": sub.J.median(), "J_floor": sub.J_floor.median(),
                       "floor_share": sub.floor_share.median(), "swing": sub.max_swing_deg.median(),
                       "clearance": sub.min_clearance_m.median(), "settling": sub.settling_time_s.median(),
                       "statuses": ", ".join(f"{k} {n}" for k, n in sub.counted_status.value_counts().items()),
                       "delivered": k, "n": n, "delivered_text": f"{k}/{n} [{rate_pct(lo)}, {rate_pct(hi)} %]"})
    share, swing = g.floor_share.median(), g.max_swing_deg.median()
    within = [v for v in share.index if swing[v] <= np.degrees(SWING_TOLERATED)]
    return {"limits": limits, "share_first": share.iloc[0], "v_first": f"{share.index[0]:g}",
            "share_last": share.iloc[-1], "v_last": f"{share.index[-1]:g}",
            "fastest": f"{max(within):g}" if within else None, "tolerated": f"{np.degrees(SWING_TOLERATED):.0f}",
            "findings": limit_findings(limits, within)}


def limit_findings(limits: list[dict], within: list[float]) -> list[str]:
    """Plain sentences from the speed-limit table: delivery per limit (grouped), the lowest J (ties named), n."""
    ns = sorted({r["n"] for r in limits})
    n = f"{ns[0]}" if len(ns) == 1 else f"{ns[0]}-{ns[-1]}"
    groups: dict[tuple, list] = {}
    for r in limits:
        groups.setdefault((r["delivered"], r["n"]), []).append(r)
    parts = [f"{k}/{m} at {_names([r['v'] for r in rs])} m/s (Wilson 95 % {rs[0]['delivered_text'].split(' ', 1)[1]})"
             for (k, m), rs in sorted(groups.items(), key=lambda t: -t[0][0] / t[0][1])]
    out = [f"Delivered (final flight reached, n = {n} seeds per limit): " + "; ".join(parts) + "."]
    best = top_tied(limits, key=lambda r: round(r["J"]), best=min)
    vs = _names([r["v"] for r in best])
    out.append(f"The lowest median best J, {best[0]['J']:.0f}, is at {vs} m/s" + (" (tied)" if len(best) > 1 else "")
               + f"; a median of {n} seeds, too few for a test between limits.")
    out.append(f"The fastest limit whose median optimum swings no more than {np.degrees(SWING_TOLERATED):.0f} deg is "
               f"{max(within):g} m/s." if within else "No limit's median optimum stays within the tolerated swing.")
    return out


def feedback_facts(fb: pd.DataFrame) -> dict:
    """The planner-feedback table rows and the medians of J per evaluation point (None unless both ran)."""
    rows = [f"| {r.feedback} | {r.seed} | {r.J:.0f} | {r.status} | {r.min_clearance_m:.3g} | {r.max_swing_deg:.1f} | "
            f"{r.settling_time_s:.1f} |" for r in fb.sort_values(["feedback", "seed"]).itertuples()]
    med = fb.groupby("feedback").J.median()
    both = {"leader", "vehicle"} <= set(med.index)
    finding = None
    if both:
        w = fb.pivot_table(index="seed", columns="feedback", values="J", aggfunc="first").dropna()
        lower = int((w["vehicle"] < w["leader"]).sum())
        finding = (f"Vehicle feedback gives a lower best J than leader feedback in {lower} of {len(w)} seeds (median "
                   f"{med['vehicle']:.0f} against {med['leader']:.0f}); n = {len(w)}, too few for a test.")
    return {"feedback": rows, "median": {"vehicle": med["vehicle"], "leader": med["leader"], "change": 100 * (
        med["vehicle"] - med["leader"]) / med["leader"]} if both else None, "feedback_finding": finding}


def commits_line(rows: list[dict]) -> str:
    """Which code made the jobs: each git commit with its number of jobs, flagged when there is more than one."""
    counts = pd.Series([str(r.get("git_commit")) for r in rows]).value_counts()
    line = "Jobs from commit(s): " + "; ".join(f"`{c}` ({n})" for c, n in sorted(counts.items())) + "."
    return line + (" **Mixed code versions.**" if len(counts) > 1 else "")


def report(out: Path, data: list[dict], command: str, feedback: list[dict]) -> None:
    """``out`` replaced by ``leader_limits.csv``, ``planner_feedback.csv`` (if any feedback job) and ``README.md``
    (which names the jobs' commits; the CSV files hold the numbers only)."""
    df = pd.DataFrame(data)
    fb = {"feedback": [], "median": None, "feedback_finding": None}
    with atomic_dir(out) as tmp:
        df.drop(columns="git_commit").to_csv(tmp / "leader_limits.csv", index=False)
        if feedback:
            frame = pd.DataFrame(feedback)
            frame.drop(columns="git_commit").to_csv(tmp / "planner_feedback.csv", index=False)
            fb = feedback_facts(frame)
        (tmp / "README.md").write_text(render(__file__, "README.md.j2", command=command, **limits_facts(df), **fb,
                                              commits=commits_line(data + feedback)))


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
