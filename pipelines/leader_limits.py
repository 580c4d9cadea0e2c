"""Leader-limit study: how the leader's speed limit decides what J measures, then reports/leader_limits/.

    python pipelines/leader_limits.py [--speeds 2,2.5,3,4,5] [--seeds 2] [--workers 2]
                                      [--sweep-dir multirun/leader_limits] [--out reports/leader_limits]

For every leader speed limit ``planner.v_max`` (the acceleration limit stays the vehicle-derived
3.36 m/s^2, sim/limits.py), DE tunes the gains on `paper` (50 x 40 = 2,000 evaluations per seed)
with the default safety-aware settings but no swing limit (``sim.swing_limit=3.14``), so the swing
the optimum needs is measured rather than refused. The report gives, per speed: the best J, the
J of the ideal straight flight at the limits (the speed floor) and its share of J, the optimum's
swing, clearance, settling time and status. docs/model.md explains the default (3 m/s) from it.

A second sweep compares the planner's evaluation point (``planner.feedback``: the field at the
payload estimated from the vehicle, the paper's description and the default, or at the virtual
leader) at the default limits, with the same DE budget and seeds.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SWING_TOLERATED = 0.7  # the default sim.swing_limit [rad]


def run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


def rows(sweep: Path) -> list[dict]:
    out = []
    for p in sorted(sweep.rglob("summary.json")):
        s = json.loads(p.read_text())
        if not isinstance(s, dict) or s.get("complete") is not True:
            continue
        from omegaconf import OmegaConf

        v = float(OmegaConf.load(p.parent / ".hydra" / "config.yaml").planner.v_max)
        out.append({"v_max": v, "seed": s["seed"], "J": s.get("objective", s["J"]), "J_time": s.get("J_time"),
                    "J_floor": s.get("J_floor"), "floor_share": s.get("floor_share"), "status": s["status"],
                    "max_swing_deg": np.degrees(s["max_swing_rad"]), "min_clearance_m": s["min_clearance_m"],
                    "settling_time_s": s["settling_time_s"]})
    return sorted(out, key=lambda r: (r["v_max"], r["seed"]))


def feedback_rows(sweep: Path) -> list[dict]:
    from omegaconf import OmegaConf

    out = []
    for p in sorted(sweep.rglob("summary.json")):
        s = json.loads(p.read_text())
        if isinstance(s, dict) and s.get("complete") is True:
            fb = str(OmegaConf.load(p.parent / ".hydra" / "config.yaml").planner.feedback)
            out.append({"feedback": fb, "seed": s["seed"], "J": s.get("objective", s["J"]), "status": s["status"],
                        "min_clearance_m": s["min_clearance_m"], "max_swing_deg": np.degrees(s["max_swing_rad"]),
                        "settling_time_s": s["settling_time_s"]})
    return out


def report(out: Path, data: list[dict], command: str, feedback: list[dict]) -> None:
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", default="2,2.5,3,4,5", help="leader speed limits [m/s] (the 60 s horizon needs >= 1.5)")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sweep-dir", default="multirun/leader_limits")
    ap.add_argument("--out", default="reports/leader_limits")
    ap.add_argument("--skip-sweep", action="store_true")
    a = ap.parse_args(argv)
    sweep = Path(a.sweep_dir) if Path(a.sweep_dir).is_absolute() else ROOT / a.sweep_dir
    if not a.skip_sweep:
        run([sys.executable, "-m", "pso_payload.run", "-m", "variant=de", "layout=paper", f"planner.v_max={a.speeds}",
             "seed=" + ",".join(map(str, range(a.seeds))), "pso.particles=50", "pso.iterations=40",
             "sim.swing_limit=3.14", "job.record=false", "job.progress=false", "hydra/launcher=joblib",
             f"hydra.launcher.n_jobs={a.workers}", f"hydra.sweep.dir={sweep}"])
        run([sys.executable, "-m", "pso_payload.run", "-m", "variant=de", "layout=paper", "planner.feedback=leader,vehicle",
             "seed=" + ",".join(map(str, range(a.seeds))), "pso.particles=50", "pso.iterations=40", "job.record=false",
             "job.progress=false", "hydra/launcher=joblib", f"hydra.launcher.n_jobs={a.workers}",
             f"hydra.sweep.dir={sweep}_feedback"])
    data = rows(sweep)
    if not data:
        print(f"leader-limit study: no complete job under {sweep}", file=sys.stderr)
        return 1
    fb_dir = sweep.parent / f"{sweep.name}_feedback"
    report(ROOT / a.out if not Path(a.out).is_absolute() else Path(a.out), data,
           " ".join(["python pipelines/leader_limits.py", *(sys.argv[1:] if argv is None else argv)]),
           feedback_rows(fb_dir) if fb_dir.is_dir() else [])
    print(f"leader-limit study: {len(data)} jobs -> {a.out}/README.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
