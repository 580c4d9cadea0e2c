"""Planner options beyond the paper (issue 20, docs/model.md §16): off = the paper's leader bitwise;
whole-body repulsion, the CBF filter on the leader, the ZV shaper at the cable's first mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pso_payload.sim.cbf import cbf_filter, work_rows
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.leader import LeaderParams, force
from pso_payload.sim.obstacles import Obstacles, distances
from pso_payload.sim.plant import VehicleParams, hanging_state
from pso_payload.sim.planner import field, step
from pso_payload.sim.scenario import Scenario
from pso_payload.sim.shaper import pendulum_mode, zv_impulses

import planner_reference as ref


# --------------------------------------------------------------------------- off = today, bitwise


@pytest.mark.parametrize("planner", [None, LeaderParams(whole_body=False, cbf=False, shaper="none")],
                         ids=["default", "planner=paper"])
def test_default_and_paper_planner_are_todays_flights_bitwise(planner):
    stored = np.load(ref.STORED)
    got = ref.flights() if planner is None else ref.flights(planner=planner)
    assert sorted(got) == sorted(stored.files)
    for name in stored.files:
        assert np.array_equal(got[name], stored[name]), name
