"""The job's numerical-error, barrier and speed-floor numbers (sim/assess.py) equal direct re-flights."""

import dataclasses

import numpy as np
import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.limits import speed_floor_J
from pso_payload.sim.gains import GAIN_NAMES


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    d = tmp_path_factory.mktemp("assess")
    cfg = C.compose(["experiment=quick", "job.record=false", "job.progress=false"])
    s = J.run_job(cfg, d)
    assert s.complete, s.error
    return s, C.build(cfg)


def test_numerical_error_column_equals_a_direct_reflight(job):
    s, spec = job
    gains = np.array([[s.gains[g] for g in GAIN_NAMES]])
    setup = spec.setup()
    fine = dataclasses.replace(setup, sim=dataclasses.replace(setup.sim, dt=1e-3, early_stop=False))
    ref = simulate(spec.scenario(), gains, setup=fine, gain_bounds=spec.space.gain_bounds)
    assert s.J_fine_step == ref.J[0] and s.fine_step_s == 1e-3
    assert s.status_fine_step == ref.status_names[0] and s.horizon_s == ref.horizon[0]
    assert s.J_fine_step_rel_error == pytest.approx(abs(s.J - ref.J[0]) / ref.J[0], rel=1e-12)
    prod = simulate(spec.scenario(), gains, setup=setup, gain_bounds=spec.space.gain_bounds)
    assert s.J == prod.J[0] == s.objective
    assert s.J_time == pytest.approx(prod.J[0] - setup.cost.weight * prod.barrier[0] - prod.swing_cost[0], rel=1e-12)
    assert s.swing_cost == prod.swing_cost[0] and setup.cost.kind == "delivery"
    assert s.barrier_s == prod.barrier[0]


def test_integration_error_column_equals_a_direct_reflight(job):
    """J_fine_plant: the plant alone at 1 ms (10 RK4 steps per 10 ms control step), the controllers still at 10 ms;
    a different flight from J_fine_step's (where the controllers run at 1 ms too) and from production."""
    s, spec = job
    gains = np.array([[s.gains[g] for g in GAIN_NAMES]])
    setup = spec.setup()
    assert setup.sim.dt == 0.01 and s.fine_step_s == 1e-3
    plant = dataclasses.replace(setup, substeps=10, sim=dataclasses.replace(setup.sim, early_stop=False))
    ref = simulate(spec.scenario(), gains, setup=plant, gain_bounds=spec.space.gain_bounds)
    assert s.J_fine_plant == ref.J[0] and s.status_fine_plant == ref.status_names[0]
    assert s.J_fine_plant_rel_error == pytest.approx(abs(s.J - ref.J[0]) / ref.J[0], rel=1e-12)
    assert s.J_fine_plant not in (s.J, s.J_fine_step)


def test_speed_floor_share(job):
    s, spec = job
    D = float(np.linalg.norm(np.asarray(s.target) - np.asarray(s.start)))
    floor = speed_floor_J(D, spec.planner.v_max, spec.planner.a_max, s.horizon_s)
    assert s.J_floor == pytest.approx(floor) and s.floor_share == pytest.approx(floor / s.J_time)
    assert 0 < s.floor_share <= 1  # no flight beats the ideal straight flight at the leader's limits


def test_flight_steps_are_counted(job):
    s, _ = job
    assert s.flight_steps > 0 and 0 <= s.pruned_flight_steps <= s.flight_steps
    assert (s.pruned_evaluations > 0) == (s.pruned_flight_steps > 0)
