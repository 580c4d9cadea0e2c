"""Bitwise regression: closed-loop results equal stored regression data.

``tests/data/closed_loop_regression.npz`` was computed by the simulator *before* the issue-12
refactor (commit 3f46e09: flat package, packed parameter arrays, one 200-line ``_fly``) for the
cases below: every per-flight output exactly, every recorded trajectory as a SHA-256 of its
float64 bytes. Any change to the kernel that changes a single bit of a result fails here; a
deliberate change of results needs new regression data (``python tests/sim/test_regression.py
--write``) and a reason in the commit. The cases pin the settings of that time explicitly
(:func:`literal`), so later changes of the defaults do not touch them: they are the
``experiment=paper_literal`` setting.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest

from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.control import paper_printed_control
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.leader import LeaderParams
from pso_payload.sim.obstacles import Obstacles
from pso_payload.sim.plant import VehicleParams
from pso_payload.sim.presets import paper_literal
from pso_payload.sim.scenario import Scenario
from pso_payload.sim.sim_config import SimConfig
from pso_payload.sim.statuses import REACHED, TIMEOUT

STORED = Path(__file__).resolve().parents[1] / "data" / "closed_loop_regression.npz"
OUTPUTS = ("J", "status", "t_end", "min_clearance", "settling_time", "max_swing", "final_error", "max_tilt",
           "path_length")
TRAJ = ("t", "quad_pos", "quad_vel", "R", "omega_body", "link_pos", "leader_pos", "leader_vel", "thrust", "torque",
        "attitude_des", "clearance")
def _gains() -> np.ndarray:
    g = np.random.default_rng(12).uniform(0.001, 1.0, (16, 6))
    g[0] = [1.0, 1.0, 1.0, 0.2357, 0.2357, 0.2357]
    return g


def _wall() -> Scenario:
    return Scenario(name="wall", start=np.zeros(3), target=np.array([30.0, 0.0, -10.0]),
                    obstacles=Obstacles.box((15.0, 0.0), (1.0, 10.0)), margin=0.5)


def cases():
    """name -> (scenario, gains, record, simulate keyword arguments)."""
    G = _gains()
    paper = make_layout("paper")
    c = {
        "default": (paper, G, (0, 3), {}),
        "printed_planner": (paper, G[:4], (), dict(planner=LeaderParams(damping=0.0, v_max=np.inf, a_max=np.inf),
                                                   sim=SimConfig(horizon=20.0))),
        "paper_printed_control": (paper, G[:4], (0,), dict(control=paper_printed_control())),
        "gusts_margin_dense": (make_layout("dense"), G[4:10], (1,), dict(sim=SimConfig(
            disturbance="gusts", gust_std=1.0, torque_dis=(0.001, 0.0, -0.002), collision_margin=0.3,
            disturbance_seed=5))),
        "noearly_sparse": (make_layout("sparse"), G[:3], (2,), dict(sim=SimConfig(early_stop=False, horizon=30.0,
                                                                                   record_every=1))),
        "tilt_diverged": (paper, G[:2], (), dict(sim=SimConfig(tilt_limit=0.05))),
        "wall_stuck": (_wall(), np.array([[1.0, 1.0, 1.0, 0.05, 0.05, 0.05], [0.3, 0.3, 0.3, 0.5, 0.5, 0.5]]), (0,),
                       {}),
        "n1_vehicle": (paper, G[:3], (0,), dict(vehicle=VehicleParams(link_masses=(0.3,), link_lengths=(0.8,)))),
        "n5_vehicle": (make_layout("static"), G[:3], (), dict(vehicle=VehicleParams(
            link_masses=(0.02, 0.03, 0.04, 0.05, 0.2), link_lengths=(0.1, 0.2, 0.15, 0.25, 0.3)))),
        "const_dist_dt5": (paper, G[8:11], (0,), dict(sim=SimConfig(dt=0.005, disturbance="constant",
                                                                    force_dis=(0.3, -0.2, 0.1), record_every=3,
                                                                    stop_hold=1.0))),
    }
    for ne in (0.0, 0.5, 2.0):
        c[f"nexp{ne}"] = (paper, G[5:8], (), dict(planner=LeaderParams(n_exp=ne)))
    return c


def literal(kwargs: dict) -> dict:
    """The keyword arguments completed with the paper-literal setting (sim.presets.paper_literal): a case's
    SimConfig / LeaderParams are rebuilt on top of it, so only the fields the case names differ."""
    base = paper_literal()
    out = dict(kwargs)
    out.setdefault("vehicle", base.vehicle)
    out.setdefault("control", base.control)
    out["cost"] = base.cost
    out["planner"] = dataclasses.replace(base.planner, **_changed(out.get("planner"), LeaderParams()))
    out["sim"] = dataclasses.replace(base.sim, **_changed(out.get("sim"), SimConfig()))
    return out


def _changed(obj, default) -> dict:
    """The fields of ``obj`` that differ from ``default`` (the case's own choices)."""
    if obj is None:
        return {}
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)
            if getattr(obj, f.name) != getattr(default, f.name)}


def flatten(name: str, res) -> dict[str, np.ndarray]:
    d = {f"{name}/{f}": np.asarray(getattr(res, f)) for f in OUTPUTS}
    for i, tr in res.trajectories.items():
        for f in TRAJ:
            a = np.ascontiguousarray(getattr(tr, f), dtype=np.float64)
            d[f"{name}/traj{i}_{f}#sha256"] = np.array(hashlib.sha256(a.tobytes()).hexdigest())
            d[f"{name}/traj{i}_{f}#shape"] = np.array(a.shape)
    return d


def compute(name: str) -> dict[str, np.ndarray]:
    scenario, gains, record, kwargs = cases()[name]
    return {f"{name}/gains": np.asarray(gains), **flatten(name, simulate(scenario, gains, record=record,
                                                                        **literal(kwargs)))}


@pytest.fixture(scope="module")
def stored():
    with np.load(STORED) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("name", list(cases()))
def test_closed_loop_is_bitwise_identical_to_the_stored_results(name, stored):
    got = compute(name)
    want = {k: v for k, v in stored.items() if k.startswith(f"{name}/")}
    assert set(got) == set(want)
    status, ferr = got[f"{name}/status"], got[f"{name}/final_error"]
    settle = literal(cases()[name][3])["sim"].settle_radius
    # the commit that stored them had one status "ok" (0) for both; timeout = not within settle_radius at the end
    assert np.all((status == TIMEOUT) == ((want[f"{name}/status"] == 0) & (ferr > settle)))
    got[f"{name}/status"] = np.where(status == TIMEOUT, REACHED, status)
    for k, v in want.items():
        if k.endswith(("#sha256", "#shape")):
            assert np.array_equal(got[k], v), k
        else:
            assert np.array_equal(got[k].astype(np.float64), v.astype(np.float64), equal_nan=True), \
                (k, got[k], v)


if __name__ == "__main__" and "--write" in sys.argv:
    out = {}
    for n in cases():
        out.update(compute(n))
    np.savez_compressed(STORED, **out)
    print(f"wrote {len(out)} arrays to {STORED}")
