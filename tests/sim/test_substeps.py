"""Plant sub-steps (Setup.substeps): the plant integrated at dt / substeps with the controllers and the leader still
held over each control step of dt, so that J's integration error can be told from the controller's rate
(docs/model.md §10, benchmarks/study_control_rate.py). Every job flies substeps = 1 (test_regression pins it bitwise).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pso_payload.sim.assess import fine_plant_setup, fine_step_setup
from pso_payload.sim.closed_loop import Setup, simulate
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.sim_config import SimConfig

# the paper study's CMA-ES seed 10 on `paper` (jobs at d1c997b): J 12363.167 at 10 ms, 12810.760 with all at 1 ms
CMAES_10 = np.array([6.9218065045721495, 6.622673849627717, 0.0012019249478611386, 2.9161540044542003,
                     5.360922742451199, 1.7044848875457599])
LOG_BOX = (1e-4, 10.0)  # the default search box in gain units (optim.space: log)


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "2"])
def test_substeps_must_be_a_positive_integer(bad):
    with pytest.raises(ValueError, match="substeps must be an integer >= 1"):
        Setup(substeps=bad)


def test_the_lane_kernel_equals_the_scalar_kernel_with_substeps():
    gains = np.random.default_rng(5).uniform(0.001, 1.0, (20, 6))
    setup = Setup(substeps=3)
    a = simulate(make_layout("paper"), gains, setup=setup, record=(4,), kernel="scalar")
    b = simulate(make_layout("paper"), gains, setup=setup, record=(4,), kernel="lanes")
    for f in ("J", "status", "t_end", "max_swing", "min_clearance", "final_error"):
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f
    assert np.array_equal(a.trajectories[4].link_pos, b.trajectories[4].link_pos)
    assert not np.array_equal(a.J, simulate(make_layout("paper"), gains, kernel="scalar").J), "substeps must act"


def test_the_integration_error_falls_at_fourth_order_with_the_controller_held():
    """Halving the plant's step divides the trajectory's error by ~16 (RK4 between held inputs): the controller and
    the leader see the same sampling instants, so nothing first order is left."""
    sim = SimConfig(horizon_mode="fixed", horizon=3.0, early_stop=False, record_every=1)

    def points(sub):
        tr = simulate(make_layout("paper"), CMAES_10, setup=Setup(sim=sim, substeps=sub), gain_bounds=LOG_BOX,
                      record=(0,)).trajectories[0]
        return np.concatenate([tr.quad_pos, tr.link_pos.reshape(len(tr.t), -1)], axis=1)

    ref = points(32)
    err = {sub: np.abs(points(sub) - ref).max() for sub in (1, 2, 4)}
    assert 1e-7 < err[1] < 1e-4  # the production step's own error [m]
    for coarse, fine in ((1, 2), (2, 4)):
        assert 12.0 < err[coarse] / err[fine] < 20.0, err


def test_a_final_flights_j_error_is_the_controllers_rate_not_the_integration():
    """The CMA-ES optimum whose J moves 3.6 % with everything at 1 ms moves less than 1e-5 with only the plant at
    1 ms: its J error (summary.json J_fine_step) is the controller's sampling rate, not numerical error."""
    setup = Setup()
    plant = fine_plant_setup(setup)
    assert plant.substeps == 10 and not plant.sim.early_stop and plant.sim.dt == setup.sim.dt
    scen = make_layout("paper")

    def J(st):
        return float(simulate(scen, CMAES_10, setup=st, gain_bounds=LOG_BOX).J[0])

    prod = J(setup)
    assert prod == 12363.167111492805  # the job's J (bitwise: substeps = 1 is the job kernel)
    no_stop = J(dataclasses.replace(setup, sim=dataclasses.replace(setup.sim, early_stop=False)))
    fine_plant, fine_all = J(plant), J(fine_step_setup(setup))
    assert abs(no_stop - fine_plant) / fine_plant < 1e-5
    assert abs(prod - fine_plant) / fine_plant < 1e-4  # with the early-stop tail
    assert abs(prod - fine_all) / fine_all > 0.03


def test_the_fine_plant_step_is_1_ms_at_any_control_step():
    for dt, k in ((0.01, 10), (0.005, 5), (0.02, 20), (0.0004, 1)):
        st = fine_plant_setup(Setup(sim=SimConfig(dt=dt)))
        assert st.substeps == k and st.sim.dt == dt and not st.sim.early_stop
    assert fine_plant_setup(Setup(), substeps=4).substeps == 4
