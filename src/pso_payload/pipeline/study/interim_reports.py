"""INTERIM: the reference and leader-limit reports, as they were in pipelines/reference.py and leader_limits.py.

Issue 22 moves these writers into ``python -m pso_payload.report.reference`` and ``python -m
pso_payload.report.leader_limits`` (the report stage, branch h-report). Until those CLIs exist the
studies call this module with the arguments those CLIs take, after the report's name
(``conf/study/reference.yaml``, ``leader_limits.yaml``: ``report``); on that merge, set
``report.module`` to the report CLI, drop the name from ``report.args`` and delete this module.

    python -m pso_payload.pipeline.study.interim_reports reference SWEEP... --layouts L,... --out DIR
        --factor F [--also SWEEP ...] --command TEXT [--minutes M]
    python -m pso_payload.pipeline.study.interim_reports leader_limits SWEEP [--feedback SWEEP] --out DIR
        --command TEXT
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

# what a search may change and still count for the layout's best known J under the default settings
# (``pso``: jobs written before the budget group, whose budget and swarm mechanics were pso.*)
SEARCH_KEYS = ("variant", "budget", "pso", "seed")
SWING_TOLERATED = 0.7  # the default sim.swing_limit [rad]


def default_settings(layout: str) -> dict:
    """The resolved default config of ``layout`` without the search's own keys (:data:`SEARCH_KEYS`)."""
    from ..config import compose, resolved_config

    return {k: v for k, v in resolved_config(compose([f"layout={layout}"])).items() if k not in SEARCH_KEYS}


def best_known(sweep_dirs: list[Path], layouts: list[str]) -> tuple[dict, list[str]]:
    """The best complete, intact job per layout under ``sweep_dirs`` whose settings are the defaults.

    Only the optimiser, its budget and the seed may differ from the layout's default config; other
    jobs are skipped and named in the returned notes (one line per directory and reason)."""
    from ..jobdir import iter_jobs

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
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def write_reference(out: Path, best: dict, command: str, minutes: float | None, factor: int, also: list[str],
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


def reference(a) -> int:
    dirs = [Path(d) for d in [*a.sweeps, *a.also]]
    gone = [str(d) for d in dirs if not d.is_dir()]
    if gone:
        print(f"reference report: no such directory: {', '.join(gone)}", file=sys.stderr)
        return 2
    layouts = [x for x in a.layouts.split(",") if x]
    best, notes = best_known(dirs, layouts)
    missing = [x for x in layouts if x not in best]
    if missing:
        print(f"reference report: no complete job for layout(s) {missing}", file=sys.stderr)
        return 1
    write_reference(Path(a.out), best, a.command, a.minutes, a.factor, a.also, notes)
    print("reference report: " + ", ".join(f"{k} J* = {v['J']:.1f}" for k, v in best.items()) + f" -> {a.out}")
    return 0


def _complete(sweep: Path):
    from omegaconf import OmegaConf

    for p in sorted(sweep.rglob("summary.json")):
        s = json.loads(p.read_text())
        if isinstance(s, dict) and s.get("complete") is True:
            yield s, OmegaConf.load(p.parent / ".hydra" / "config.yaml")


def limit_rows(sweep: Path) -> list[dict]:
    out = [{"v_max": float(cfg.planner.v_max), "seed": s["seed"], "J": s.get("objective", s["J"]),
            "J_time": s.get("J_time"), "J_floor": s.get("J_floor"), "floor_share": s.get("floor_share"),
            "status": s["status"], "max_swing_deg": np.degrees(s["max_swing_rad"]),
            "min_clearance_m": s["min_clearance_m"], "settling_time_s": s["settling_time_s"]}
           for s, cfg in _complete(sweep)]
    return sorted(out, key=lambda r: (r["v_max"], r["seed"]))


def feedback_rows(sweep: Path) -> list[dict]:
    return [{"feedback": str(cfg.planner.feedback), "seed": s["seed"], "J": s.get("objective", s["J"]),
             "status": s["status"], "min_clearance_m": s["min_clearance_m"],
             "max_swing_deg": np.degrees(s["max_swing_rad"]), "settling_time_s": s["settling_time_s"]}
            for s, cfg in _complete(sweep)]


def write_leader_limits(out: Path, data: list[dict], command: str, feedback: list[dict]) -> None:
    import pandas as pd

    out.mkdir(parents=True, exist_ok=True)
    df = pd.DataFrame(data)
    df.to_csv(out / "leader_limits.csv", index=False)
    g = df.groupby("v_max")
    lines = ["# Leader-limit study", "", f"Built by `{command}` from the jobs' summary.json files.", "",
             "DE on `paper` (2,000 evaluations per seed), default settings, no swing limit; a_max = 3.36 m/s^2.", "",
             "| v_max [m/s] | best J (median of seeds) | speed floor J | floor share | max swing [deg] | "
             "min clearance [m] | settling [s] | statuses |", "|---|---|---|---|---|---|---|---|"]
    for v, sub in g:
        st = ", ".join(f"{k} {n}" for k, n in sub.status.value_counts().items())
        lines.append(f"| {v:g} | {sub.J.median():.0f} | {sub.J_floor.median():.0f} | {sub.floor_share.median():.2f} | "
                     f"{sub.max_swing_deg.median():.1f} | {sub.min_clearance_m.median():.2f} | "
                     f"{sub.settling_time_s.median():.1f} | {st} |")
    share = g.floor_share.median()
    swing = g.max_swing_deg.median()
    within = [v for v in share.index if swing[v] <= np.degrees(SWING_TOLERATED)]
    fastest = max(within) if within else None
    lines += ["", f"The speed floor's share of J falls from {share.iloc[0]:.2f} at {share.index[0]:g} m/s to "
              f"{share.iloc[-1]:.2f} at {share.index[-1]:g} m/s. "
              + (f"The fastest limit whose optimum swings no more than the tolerated {np.degrees(SWING_TOLERATED):.0f} "
                 f"deg (sim.swing_limit) is {fastest:g} m/s." if fastest is not None else
                 f"No optimum stays within the tolerated {np.degrees(SWING_TOLERATED):.0f} deg of swing."), ""]
    if feedback:
        fb = pd.DataFrame(feedback)
        fb.to_csv(out / "planner_feedback.csv", index=False)
        lines += ["## Planner evaluation point", "", "DE on `paper`, default settings (swing limit on), per seed:", "",
                  "| planner.feedback | seed | J | status | min clearance [m] | max swing [deg] | settling [s] |",
                  "|---|---|---|---|---|---|---|"]
        for r in fb.sort_values(["feedback", "seed"]).itertuples():
            lines.append(f"| {r.feedback} | {r.seed} | {r.J:.0f} | {r.status} | {r.min_clearance_m:.3g} | "
                         f"{r.max_swing_deg:.1f} | {r.settling_time_s:.1f} |")
        med = fb.groupby("feedback").J.median()
        if {"leader", "vehicle"} <= set(med.index):
            lines += ["", f"Median best J: vehicle feedback {med['vehicle']:.0f}, leader feedback {med['leader']:.0f} "
                      f"({100 * (med['vehicle'] - med['leader']) / med['leader']:+.1f} %).", ""]
    (out / "README.md").write_text("\n".join(lines))


def leader_limits(a) -> int:
    sweep = Path(a.sweep)
    data = limit_rows(sweep) if sweep.is_dir() else []
    if not data:
        print(f"leader-limit report: no complete job under {sweep}", file=sys.stderr)
        return 1
    fb = Path(a.feedback) if a.feedback else None
    write_leader_limits(Path(a.out), data, a.command, feedback_rows(fb) if fb is not None and fb.is_dir() else [])
    print(f"leader-limit report: {len(data)} jobs -> {a.out}/README.md")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="report", required=True)
    ref = sub.add_parser("reference", help="best known J per layout: best_known.json and README.md")
    ref.add_argument("sweeps", nargs="+")
    ref.add_argument("--layouts", required=True)
    ref.add_argument("--factor", type=int, required=True)
    ref.add_argument("--also", action="append", default=[], help="another sweep directory whose jobs with the default "
                     "settings count too (repeatable)")
    ref.add_argument("--minutes", type=float, default=None, help="the searches' wall time [min] (omit: rebuilt)")
    lim = sub.add_parser("leader_limits", help="the leader-limit study: README.md and CSV tables")
    lim.add_argument("sweep")
    lim.add_argument("--feedback", default=None)
    for p in (ref, lim):
        p.add_argument("--out", required=True)
        p.add_argument("--command", required=True)
    a = ap.parse_args(argv)
    return reference(a) if a.report == "reference" else leader_limits(a)


if __name__ == "__main__":
    raise SystemExit(main())
