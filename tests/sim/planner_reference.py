"""Reference flights of the default planner, stored before the planner options of issue 20 existed.

``python tests/sim/planner_reference.py --write`` (run on the commit before issue 20) wrote
``tests/data/planner_default_reference.npz``; tests/sim/test_planners.py flies the same cases with the
default planner and with ``planner=paper`` and compares J, status and every recorded trajectory (SHA-256
of its float64 bytes) bitwise. Rewritten once since, for a deliberate change of results (2026-12-18: under
cost=delivery a failure also pays the timeout penalty of its held error, and a collision one do-nothing cost
more; docs/model.md §14): only the J of the 7 colliding flights changed, every status and trajectory hash is
the one stored before issue 20.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np

from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.layouts import make_layout

STORED = Path(__file__).resolve().parents[1] / "data" / "planner_default_reference.npz"
TRAJ = ("t", "quad_pos", "link_pos", "leader_pos", "leader_vel", "thrust", "torque", "clearance")


def gains() -> np.ndarray:
    g = np.random.default_rng(20).uniform(0.01, 3.0, (4, 6))
    g[0] = [0.00656, 0.0216, 0.515, 1.01, 4.35, 3.06]  # a tuned paper-budget optimum (docs/model.md §13)
    return g


def flights(**kwargs) -> dict:
    """name -> array: J, status and the trajectory hashes of the reference cases (default settings)."""
    out = {}
    for layout in ("paper", "dense"):
        res = simulate(make_layout(layout), gains(), record=(0, 1), gain_bounds=(1e-4, 10.0), **kwargs)
        out[f"{layout}_J"] = np.asarray(res.J)
        out[f"{layout}_status"] = np.asarray(res.status)
        for i, tr in sorted(res.trajectories.items()):
            out[f"{layout}_traj{i}"] = trajectory_hash(tr)
    return out


def trajectory_hash(tr) -> np.ndarray:
    """SHA-256 of a recorded trajectory's TRAJ arrays (float64 bytes), as a 0-d array."""
    h = hashlib.sha256()
    for name in TRAJ:
        h.update(np.ascontiguousarray(getattr(tr, name), dtype=np.float64).tobytes())
    return np.array(h.hexdigest())


if __name__ == "__main__":
    if "--write" in sys.argv:
        np.savez(STORED, **flights())
        print("wrote", STORED)
