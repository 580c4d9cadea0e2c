"""Planner parameters tuned beside the six gains (issue 20 item 2, sim/tuned.py, docs/model.md §16.5): a tuned
column flies exactly what the record's value flies, per particle, and a (N, 6 + m) batch is its particles."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pso_payload.sim.closed_loop import Setup, check_gains, simulate
from pso_payload.sim.leader import LeaderParams
from pso_payload.sim.obstacles import Obstacles
from pso_payload.sim.scenario import Scenario
from pso_payload.sim.sim_config import SimConfig
from pso_payload.sim.tuned import TUNABLE, gain_names

# a pillar next to the straight line, near enough that the CBF filter acts (gamma and margin change the flight)
PILLAR = Scenario(name="pillar", start=np.array([0.0, 0.0, 0.0]), target=np.array([12.0, 0.0, -2.0]),
                  obstacles=Obstacles.cylinder((6.0, 0.6), 1.0), margin=0.5)
SIX = np.array([0.002, 0.002, 0.002, 0.5, 0.5, 0.5])
SIM = SimConfig(dt=0.01, horizon=20.0)
FIELDS = ("J", "status", "t_end", "min_clearance", "settling_time", "max_swing", "final_error", "path_length")


def _same(a, b, i=None, j=None):
    for f in FIELDS:
        x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        x = x if i is None else x[..., i]
        y = y if j is None else y[..., j]
        assert np.array_equal(x, y, equal_nan=True), f


@pytest.mark.parametrize("name, value", [("cbf_gamma", 0.3), ("cbf_gamma", 7.0), ("cbf_margin", 0.2),
                                         ("cbf_margin", 1.3)])
def test_a_tuned_column_flies_bitwise_like_the_records_value(name, value):
    fixed = simulate(PILLAR, SIX[None], planner=LeaderParams(cbf=True, **{name: value}), sim=SIM, record=(0,))
    tuned = simulate(PILLAR, np.append(SIX, value)[None], planner=LeaderParams(cbf=True, tune=(name,)), sim=SIM,
                     record=(0,))
    _same(fixed, tuned)
    assert np.array_equal(fixed.trajectories[0].leader_pos, tuned.trajectories[0].leader_pos)
    default = simulate(PILLAR, SIX[None], planner=LeaderParams(cbf=True), sim=SIM)
    assert not np.array_equal(default.J, fixed.J)  # the parameter matters on this scenario (the test can fail)


def test_a_batch_of_different_parameters_per_particle_is_its_particles_flown_one_by_one():
    lp = LeaderParams(cbf=True, tune=("cbf_margin", "cbf_gamma"))
    G = np.array([np.append(SIX, [m, g]) for m, g in ((0.1, 0.2), (0.8, 1.0), (1.5, 12.0), (0.4, 40.0))])
    scen = [PILLAR, dataclasses.replace(PILLAR, obstacles=Obstacles.cylinder((5.0, -0.5), 1.2))]
    batch = simulate(scen, G, planner=lp, sim=SIM)
    for i in range(len(G)):
        one = simulate(scen, G[i:i + 1], planner=lp, sim=SIM)
        _same(batch, one, i, 0)
    assert len(set(np.asarray(batch.J)[0].tolist())) == len(G)  # the particles differ


def test_the_gain_vector_width_and_the_tuned_boxes_are_checked():
    lp = LeaderParams(cbf=True, tune=("cbf_gamma",))
    with pytest.raises(ValueError, match=r"shape \(N, 7\)"):
        check_gains(SIX[None], planner=lp)
    with pytest.raises(ValueError, match="cbf_gamma must be in"):
        check_gains(np.append(SIX, 60.0)[None], planner=lp)
    assert check_gains(np.append(SIX, 2.0)[None], planner=lp).shape == (1, 7)
    assert gain_names(lp.tune)[6:] == ("cbf_gamma",)
    rec = lp.record()
    assert (int(rec["tune_cbf_gamma"]), int(rec["tune_cbf_margin"])) == (6, -1)
    assert (int(LeaderParams().record()["tune_cbf_gamma"]), int(LeaderParams().record()["tune_cbf_margin"])) == (-1, -1)


@pytest.mark.parametrize("kwargs, match", [
    ({"tune": ("cbf_gamma",)}, "planner.cbf is false"),
    ({"cbf": True, "tune": ("rho0",)}, "unknown parameter 'rho0'"),
    ({"cbf": True, "tune": ("cbf_gamma", "cbf_gamma")}, "twice"),
    ({"cbf": True, "tune": "cbf_gamma"}, "must be a list"),
    ({"cbf_margin_bounds": (0.0, 2.0)}, "planner.cbf_margin_bounds"),
    ({"cbf_gamma_bounds": (0.1, 80.0)}, "planner.cbf_gamma_bounds"),
])
def test_bad_tune_settings_are_refused_naming_the_key(kwargs, match):
    with pytest.raises(ValueError, match=match) as e:
        LeaderParams(**kwargs)
    assert "planner." in str(e.value)
    if "tune" in kwargs and kwargs.get("tune") != "cbf_gamma":
        assert all(n in str(e.value) for n in TUNABLE)  # the allowed values are named


def test_an_untuned_setup_flies_the_six_gains_as_before():
    a = simulate(PILLAR, SIX[None], setup=Setup(planner=LeaderParams(cbf=True), sim=SIM))
    b = simulate(PILLAR, SIX[None], planner=LeaderParams(cbf=True, tune=()), sim=SIM)
    _same(a, b)
