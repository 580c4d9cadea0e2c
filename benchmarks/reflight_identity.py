"""Do stored jobs' best gains fly the same with this tree's code? The cheap check beside job_identity.py.

    PYTHONPATH=src python benchmarks/reflight_identity.py SWEEP_DIR [SWEEP_DIR ...]

Every complete job under the sweep directories has its best gains flown once on its training scenarios with its own
resolved config (pipeline.evaluate.job_spec: the config hash must match) and the result compared with its
summary.json, bit for bit: the objective, max tilt, max swing, min clearance and end time. One flight per job instead
of job_identity.py's whole optimisation, so it checks a kernel change on every final flight of every study in
minutes; it does not check the optimiser's path (job_identity.py does). Prints every difference and exits 1 if any.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pso_payload.pipeline.evaluate import job_spec
from pso_payload.pipeline.jobdir import read_summary
from pso_payload.sim.assess import objective
from pso_payload.sim.closed_loop import simulate

FIELDS = {"max_tilt_rad": "max_tilt", "max_swing_rad": "max_swing", "min_clearance_m": "min_clearance",
          "t_end_s": "t_end"}  # summary.json key -> BatchResult field (of the first training scenario)


def differences(job: Path) -> list[str]:
    """The outputs of ``job`` that its best gains, flown again, do not reproduce bit for bit."""
    summ = read_summary(job)
    spec = job_spec(job, summ)
    scen = spec.training_scenarios()
    names = summ.gain_names or list(summ.gains)
    g = np.array([[summ.gains[k] for k in names]])
    kw = {"gain_bounds": (np.asarray(summ.gain_lower), np.asarray(summ.gain_upper))} if summ.gain_lower else {}
    r = simulate(scen, g, setup=spec.setup(), **kw)
    got = {"objective": objective(r, len(scen), spec.scenario_config.aggregate, spec.scenario_config.alpha)}
    got.update({key: float(np.atleast_2d(getattr(r, f))[0, 0]) for key, f in FIELDS.items()})
    return [f"{job}: {key} stored {getattr(summ, key)!r}, flown {v!r}" for key, v in got.items()
            if getattr(summ, key) != v]


def main(argv=None) -> int:
    dirs = sys.argv[1:] if argv is None else list(argv)
    if not dirs:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    jobs = [s.parent for d in dirs for s in sorted(Path(d).rglob("summary.json"))]
    jobs = [j for j in jobs if (s := read_summary(j)).complete and s.gains]
    bad = [line for j in jobs for line in differences(j)]
    for line in bad:
        print(line)
    print(f"{len(jobs)} jobs, {len(bad)} differences")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
