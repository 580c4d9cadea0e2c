"""Study (not a timed benchmark): how much of a final flight's J error is integration error, how much the controller's rate.

    python benchmarks/study_control_rate.py SWEEP_DIR [SWEEP_DIR ...] [--csv FILE] [--substeps K]

Every complete job under the sweep directories has its best gains flown again on its training scenarios four ways:
``prod`` as the job flew them (summary.json's objective, checked); ``no_stop`` the same without early stop;
``plant`` the plant at dt / substeps (1 ms) with the controllers and the leader still every dt = 10 ms, no early stop
(assess.fine_plant_setup: the same digital controller integrated more finely); ``fine`` everything at 1 ms, no early
stop (assess.fine_step_setup: what summary.json's J_fine_step is, a controller run ten times as often). The
relative errors: ``err_fine`` = |prod - fine| / fine (the report's J error), ``err_plant`` = |prod - plant| / plant
(integration and early-stop tail), ``err_integ`` = |no_stop - plant| / plant (integration alone), ``rate`` =
|plant - fine| / fine (the controller's rate). docs/model.md §10 quotes the output.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from pso_payload.pipeline.evaluate import job_spec, tuned_gains
from pso_payload.pipeline.jobdir import iter_jobs
from pso_payload.sim.assess import fine_plant_setup, fine_step_setup, objective
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.statuses import STATUS

WAYS = ("prod", "no_stop", "plant", "fine")


def fly(job: Path, summ, substeps: int | None) -> dict:
    spec = job_spec(job, summ)
    setup = spec.setup()
    scen = spec.training_scenarios()
    g = tuned_gains(job, summ, spec)
    setups = {"prod": setup, "no_stop": dataclasses.replace(setup, sim=dataclasses.replace(setup.sim, early_stop=False)),
              "plant": fine_plant_setup(setup, substeps), "fine": fine_step_setup(setup)}
    sc = spec.scenario_config
    row = {"job": str(job), "variant": summ.variant, "layout": summ.layout, "seed": summ.seed}
    for w, st in setups.items():
        r = simulate(scen, g, setup=st, gain_bounds=spec.space.gain_bounds)
        row[w] = objective(r, len(scen), sc.aggregate, sc.alpha)
        row[f"status_{w}"] = STATUS[int(np.atleast_2d(r.status)[0, 0])]
        row[f"swing_{w}"] = float(np.atleast_2d(r.max_swing)[0, 0])
    if row["prod"] != summ.objective:  # bitwise: the job's own flight
        raise SystemExit(f"{job}: prod J {row['prod']!r} != summary objective {summ.objective!r} (not the job's code?)")
    row["err_fine"] = abs(row["prod"] - row["fine"]) / abs(row["fine"])
    row["err_plant"] = abs(row["prod"] - row["plant"]) / abs(row["plant"])
    row["err_integ"] = abs(row["no_stop"] - row["plant"]) / abs(row["plant"])
    row["rate"] = abs(row["plant"] - row["fine"]) / abs(row["fine"])
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep directories (every complete job under them)")
    ap.add_argument("--csv", help="write one row per job here")
    ap.add_argument("--substeps", type=int, help="plant steps per control step for 'plant' (default: dt / 1 ms)")
    a = ap.parse_args(argv)
    import pandas as pd

    rows = [fly(rec.dir, rec.summary, a.substeps) for rec in iter_jobs(a.dirs) if rec.complete and rec.summary.gains]
    if not rows:
        print("no complete jobs found", file=sys.stderr)
        return 1
    df = pd.DataFrame(rows)
    if a.csv:
        df.to_csv(a.csv, index=False)
    n = len(df)
    print(f"{n} final flights")
    for col, what in (("err_fine", "prod vs all at 1 ms (the report's J error)"),
                      ("err_plant", "prod vs plant at 1 ms, control at 10 ms (integration + early-stop tail)"),
                      ("err_integ", "no early stop vs plant at 1 ms (integration alone)"),
                      ("rate", "plant at 1 ms vs all at 1 ms (the controller's rate)")):
        x = df[col]
        print(f"  {what}: above 1 %: {int((x > 0.01).sum())} of {n}; median {x.median():.3g}, max {x.max():.3g}")
    for w in ("plant", "fine"):
        ch = int((df[f"status_{w}"] != df["status_prod"]).sum())
        print(f"  status differs from prod at '{w}': {ch} of {n}")
    by = df.groupby("layout").agg(flights=("err_fine", "size"), fine_gt1=("err_fine", lambda x: int((x > 0.01).sum())),
                                  plant_gt1=("err_plant", lambda x: int((x > 0.01).sum())),
                                  integ_max=("err_integ", "max"), plant_max=("err_plant", "max"), rate_max=("rate", "max"))
    print(by.to_string())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
