"""Where a job's flight time goes, by how each flight ends (issue 21.3: what an early end could save at most).

    python benchmarks/steps_by_status.py JOB_DIR [JOB_DIR ...]

Flies every evaluation of each job again (its particles.parquet gains, on its training scenarios, with its
own resolved settings, without pruning bounds) and prints, per final status, the number of flights, their
share of the flown particle-steps (sum of t_end / dt) and their mean end time. An exact early end can only
shorten flights that run on past the moment their outcome is decided: at most the `timeout` share (a flight
proven unable to deliver), since a collision, swing or stuck flight already ends when it fails and a
delivered one when it settles. One scenario per job (K = 1) only; numba on the threads it is given.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pso_payload.pipeline.evaluate import job_spec
from pso_payload.pipeline.jobdir import read_summary
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.gains import GAIN_NAMES


def steps_by_status(job: Path) -> dict:
    summary = read_summary(job)
    spec = job_spec(job, summary)
    (scenario,) = spec.training_scenarios()
    table = pq.read_table(job / "particles.parquet").to_pandas()
    gains = table[list(GAIN_NAMES)].to_numpy(np.float64)
    res = simulate(scenario, gains, setup=spec.setup(), gain_bounds=spec.space.gain_bounds)
    steps = np.round(res.t_end / spec.sim.dt)
    names = np.asarray(res.status_names)
    rows = {s: (int((names == s).sum()), float(steps[names == s].sum() / steps.sum()),
                float(res.t_end[names == s].mean())) for s in sorted(set(names))}
    return {"job": f"{summary.variant} seed {summary.seed} on {summary.layout}", "flights": len(names),
            "steps": float(steps.sum()), "rows": rows}


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    for d in argv:
        r = steps_by_status(Path(d))
        print(f"{r['job']}: {r['flights']} flights, {r['steps'] / 1e6:.2f} M particle-steps")
        print("  status      flights  share of steps  mean end [s]")
        for s, (n, share, t) in r["rows"].items():
            print(f"  {s:<10} {n:>8}  {100 * share:>13.1f} %  {t:>12.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
