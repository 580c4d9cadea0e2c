"""Do stored jobs' best gains fly the same with this tree's code? The cheap check beside job_identity.py.

    PYTHONPATH=src python benchmarks/reflight_identity.py SWEEP_DIR [SWEEP_DIR ...]

Every complete job under the sweep directories (pipeline.jobdir.iter_jobs: manifest verified) has its best gains
(pipeline.evaluate.tuned_gains) flown once on its training scenarios with its own resolved config
(pipeline.evaluate.job_spec: the config hash must match) and the result compared with its
summary.json, bit for bit: the objective, max tilt, max swing, min clearance and end time. One flight per job instead
of job_identity.py's whole optimisation, so it checks a kernel change on every final flight of every study in
minutes; it does not check the optimiser's path (job_identity.py does). Prints every difference and exits 1 if any.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pso_payload.pipeline.evaluate import job_spec, tuned_gains
from pso_payload.pipeline.jobdir import iter_jobs
from pso_payload.sim.assess import objective
from pso_payload.sim.closed_loop import simulate

FIELDS = {"max_tilt_rad": "max_tilt", "max_swing_rad": "max_swing", "min_clearance_m": "min_clearance",
          "t_end_s": "t_end"}  # summary.json key -> BatchResult field (of the first training scenario)


def differences(job: Path, summ) -> list[str]:
    """The outputs of ``job`` (its summary ``summ``) that its best gains, flown again, do not reproduce bit for bit."""
    spec = job_spec(job, summ)
    scen = spec.training_scenarios()
    r = simulate(scen, tuned_gains(job, summ, spec), setup=spec.setup(), gain_bounds=spec.space.gain_bounds)
    got = {"objective": objective(r, len(scen), spec.scenario_config.aggregate, spec.scenario_config.alpha)}
    got.update({key: float(np.atleast_2d(getattr(r, f))[0, 0]) for key, f in FIELDS.items()})
    return [f"{job}: {key} stored {getattr(summ, key)!r}, flown {v!r}" for key, v in got.items()
            if getattr(summ, key) != v]


def main(argv=None) -> int:
    dirs = sys.argv[1:] if argv is None else list(argv)
    if not dirs:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    jobs = [(rec.dir, rec.summary) for rec in iter_jobs(dirs) if rec.complete and rec.summary.gains]
    bad = [line for j, summ in jobs for line in differences(j, summ)]
    for line in bad:
        print(line)
    print(f"{len(jobs)} jobs, {len(bad)} differences")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
