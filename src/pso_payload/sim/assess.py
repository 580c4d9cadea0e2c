"""What a job reports about its best gains beyond J (docs/model.md, numerical error and speed floor).

* ``J_ref`` (its summary.json key): the same objective flown at ``FINE_DT`` = 1 ms without early stop (the error of
  the production J comes from the 10 ms step, first order through the controller's sampling and
  the leader's Euler step, and from the early-stop tail); ``J_rel_error`` = |J - J_ref| / J_ref.
  A difference between two optimisers smaller than this is within numerical error.
* ``status_fine_step`` (and ``train_status_fine_step`` per training scenario when K > 1): how
  that 1 ms flight ended; a flight whose status differs from the production one sits on a cliff
  of J (docs/model.md §10), and the 1 ms status is the one the rates count.
* ``J_fine_plant`` (``J_fine_plant_rel_error``, ``status_fine_plant``): the objective with
  only the plant at 1 ms (:func:`fine_plant_setup`), the controllers and the leader still sampled every dt: J_ref's
  error split into the integration's share (this one) and the controllers' sampling (the rest; docs/model.md §10).
* ``J_time``, ``barrier_s`` and ``swing_cost``: J split into the paper's eq (24) (with any failure
  penalty), the barrier integral and the peak-swing term (safe: J = J_time + weight x barrier;
  delivery: J = J_time + weight x barrier + swing_cost).
* ``horizon_s`` (``train_horizon_s`` per training scenario when K > 1): the horizon flown [s].
* ``J_floor`` and ``floor_share``: the J of the ideal straight flight at the leader's limits
  (limits.speed_floor_J, over the first scenario's horizon) and its share of J_time: the part of J
  no gain can remove.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .closed_loop import Setup, simulate
from .fitness import aggregate_costs
from .gains import GAIN_BOUNDS
from .limits import speed_floor_J
from .statuses import STATUS

FINE_DT = 1e-3  # [s]: the fine step at which J_ref is flown


def fine_step_setup(setup: Setup, dt: float = FINE_DT) -> Setup:
    """The setup at step ``dt`` without early stop (and without recording rows beyond the bound)."""
    return dataclasses.replace(setup, sim=dataclasses.replace(setup.sim, dt=dt, early_stop=False))


def fine_plant_setup(setup: Setup, substeps: int | None = None) -> Setup:
    """The setup with the plant at sim.dt / ``substeps`` (None: the whole number nearest sim.dt / FINE_DT, at least 1;
    10 at the default 10 ms) and the controllers and the leader still every sim.dt, without early stop: the same
    sampled controller integrated more finely, so J's change is the integration error alone (docs/model.md §10;
    summary.json ``J_fine_plant``; benchmarks/study_control_rate.py for a whole sweep)."""
    k = max(1, round(setup.sim.dt / FINE_DT)) if substeps is None else substeps
    return dataclasses.replace(setup, substeps=k, sim=dataclasses.replace(setup.sim, early_stop=False))


def objective(res, n_scenarios: int, aggregate: str, alpha: float) -> float:
    J = np.atleast_2d(res.J)
    return float(J[0, 0] if n_scenarios == 1 else aggregate_costs(J, aggregate, alpha)[0])


def assess(gains, scenarios, setup: Setup, aggregate: str = "mean", alpha: float = 0.8,
           gain_bounds=GAIN_BOUNDS) -> dict:
    """Summary numbers of ``gains`` (6,) on the training ``scenarios`` (see the module docstring); ``gain_bounds``:
    the box the gains were searched in (closed_loop.check_gains)."""
    g = np.asarray(gains, dtype=np.float64)[None, :]
    scenarios = list(scenarios)
    k = len(scenarios)
    prod = simulate(scenarios, g, setup=setup, gain_bounds=gain_bounds)
    fine = simulate(scenarios, g, setup=fine_step_setup(setup), gain_bounds=gain_bounds)
    plant = simulate(scenarios, g, setup=fine_plant_setup(setup), gain_bounds=gain_bounds)
    J, J_ref = objective(prod, k, aggregate, alpha), objective(fine, k, aggregate, alpha)
    J_plant = objective(plant, k, aggregate, alpha)
    weight = setup.cost.weight if setup.cost.kind in ("safe", "delivery") else 0.0
    swing_cost = np.atleast_2d(prod.swing_cost)[:, 0]
    J_time = np.atleast_2d(prod.J)[:, 0] - weight * np.atleast_2d(prod.barrier)[:, 0] - swing_cost
    horizon = np.atleast_2d(prod.horizon)[:, 0]
    first = scenarios[0]
    floor = speed_floor_J(float(np.linalg.norm(np.asarray(first.target) - np.asarray(first.start))),
                          setup.planner.v_max, setup.planner.a_max, float(horizon[0]))
    fine_status = [STATUS[int(s)] for s in np.atleast_2d(fine.status)[:, 0]]
    out = {
        "objective": J, "J_ref": J_ref, "J_rel_error": abs(J - J_ref) / abs(J_ref) if J_ref else float("nan"),
        "reference_dt_s": FINE_DT, "status_fine_step": fine_status[0], "J_time": float(J_time[0]),
        "barrier_s": float(np.atleast_2d(prod.barrier)[0, 0]), "swing_cost": float(swing_cost[0]),
        "J_floor": floor, "floor_share": floor / float(J_time[0]) if J_time[0] > 0 else float("nan"),
        "horizon_s": float(horizon[0]), "J_fine_plant": J_plant,
        "J_fine_plant_rel_error": abs(J - J_plant) / abs(J_plant) if J_plant else float("nan"),
        "status_fine_plant": STATUS[int(np.atleast_2d(plant.status)[0, 0])],
    }
    if k > 1:
        out["train_J"] = [float(x) for x in np.atleast_2d(prod.J)[:, 0]]
        out["train_status"] = [STATUS[int(s)] for s in np.atleast_2d(prod.status)[:, 0]]
        out["train_status_fine_step"] = fine_status
        out["train_horizon_s"] = [float(x) for x in horizon]
        out["train_seeds"] = [s.seed for s in scenarios]
    return out
