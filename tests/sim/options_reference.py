"""Reference flights of the planner options (issue 20), stored before their obstacle culls (docs/model.md §15).

``python tests/sim/options_reference.py --write`` (run at e953ffa, before whole_body.whole_body_force_culled and
cbf.collect_constraints_culled existed) wrote ``tests/data/planner_options_reference.npz``: on `paper` and `dense`,
five gain vectors each with the whole-body field, the CBF filter, the ZV shaper, all three, all three with the field
at the leader, and the CBF with its rate and margin tuned per particle; every output of the batch
(closed_loop.BatchResult.FIELDS) and the trajectory hashes (SHA-256 of the float64 bytes) of two recorded
particles. tests/sim/test_planners.py flies the same cases with both kernels and compares every one bitwise.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from planner_reference import trajectory_hash

from pso_payload.sim.closed_loop import BatchResult, simulate
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.leader import LeaderParams

STORED = Path(__file__).resolve().parents[1] / "data" / "planner_options_reference.npz"
OPTIONS = {
    "whole_body": dict(whole_body=True),
    "cbf": dict(cbf=True),
    "zv": dict(shaper="zv"),
    "all": dict(whole_body=True, cbf=True, shaper="zv"),
    "all_at_leader": dict(whole_body=True, cbf=True, shaper="zv", feedback="leader"),
    "cbf_tuned": dict(cbf=True, tune=("cbf_gamma", "cbf_margin")),
}


def gains(name: str) -> np.ndarray:
    rng = np.random.default_rng(21)
    g = 10.0 ** rng.uniform(-3.0, 0.5, (5, 6))
    g[0] = [0.00656, 0.0216, 0.515, 1.01, 4.35, 3.06]  # a tuned paper-budget optimum (docs/model.md §13)
    if name == "cbf_tuned":  # gamma [1/s], margin [m] per particle, inside their boxes
        g = np.column_stack([g, rng.uniform(0.3, 4.0, 5), rng.uniform(0.3, 1.5, 5)])
    return g


def flights(kernel: str = "lanes") -> dict:
    """name -> array: every output and the trajectory hashes of every case."""
    out = {}
    for layout in ("paper", "dense"):
        for name, opts in OPTIONS.items():
            res = simulate(make_layout(layout), gains(name), planner=LeaderParams(**opts), record=(0, 3),
                           gain_bounds=(1e-4, 10.0), kernel=kernel)
            key = f"{layout}_{name}"
            for field in BatchResult.FIELDS:
                out[f"{key}_{field}"] = np.asarray(getattr(res, field))
            for i, tr in sorted(res.trajectories.items()):
                out[f"{key}_traj{i}"] = trajectory_hash(tr)
    return out


if __name__ == "__main__":
    if "--write" in sys.argv:
        np.savez(STORED, **flights())
        print("wrote", STORED)
