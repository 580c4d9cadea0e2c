"""The optimisers' fitness: gains (N, 6) -> objective (N,) over K scenarios, one kernel call per batch.

With one scenario the objective is J itself (eq 24, or J_safe for cost=safe). With K scenarios
(robust tuning) every particle of a batch flies the same K scenarios (common random numbers) and
the objective aggregates their J:

* ``mean``: (1/K) sum_k J_k;
* ``cvar``: the mean of the m = ceil((1 - alpha) K) largest J_k (conditional value at risk at
  level alpha; alpha = 0 is the mean, m = 1 the worst case);
* ``worst``: max_k J_k.

A collision (or any failure) in one scenario adds that flight's penalty, so it raises every
aggregate. Pruning (optim/base.py): every J_k >= 0, so a particle's objective exceeds its bound
b as soon as one flight's running J exceeds K b (mean), m b (cvar) or b (worst); each flight is
given that per-flight bound and the objective is then returned as a lower bound (the flights that
stopped contribute their running J). Exact wherever it is not flagged.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .closed_loop import Setup, pack, simulate
from .gains import GAIN_BOUNDS
from .statuses import PRUNED

AGGREGATES = ("mean", "cvar", "worst")


class Bounded(NamedTuple):
    """A bounded evaluation (optim.base's contract): ``values`` (N,), ``exact`` (N,) bool, False = lower bound."""

    values: np.ndarray
    exact: np.ndarray


def tail_count(k: int, aggregate: str, alpha: float) -> int:
    """How many of the k scenario costs the aggregate averages (mean: k, worst: 1, cvar: ceil((1-alpha) k))."""
    if aggregate == "mean":
        return k
    if aggregate == "worst":
        return 1
    return max(1, math.ceil((1.0 - alpha) * k - 1e-12))


def aggregate_costs(J: np.ndarray, aggregate: str = "mean", alpha: float = 0.8) -> np.ndarray:
    """(K, N) scenario costs -> (N,) objective (see the module docstring)."""
    J = np.asarray(J, dtype=np.float64)
    if aggregate not in AGGREGATES:
        raise ValueError(f"aggregate must be one of {AGGREGATES}, got {aggregate!r}")
    m = tail_count(J.shape[0], aggregate, alpha)
    if aggregate == "mean":
        return J.mean(axis=0)
    return np.sort(J, axis=0)[-m:].mean(axis=0)


class Fitness:
    """Batched, bounded objective over fixed scenarios (packed once). ``last`` keeps the last BatchResult."""

    accepts_bound = True

    def __init__(self, scenarios, setup: Setup, aggregate: str = "mean", alpha: float = 0.8,
                 gain_bounds=GAIN_BOUNDS):
        if aggregate not in AGGREGATES:
            raise ValueError(f"aggregate must be one of {AGGREGATES}, got {aggregate!r}")
        if not (isinstance(alpha, (int, float)) and 0.0 <= alpha < 1.0):
            raise ValueError(f"alpha must be in [0, 1), got {alpha!r}")
        self.setup, self.aggregate, self.alpha, self.gain_bounds = setup, aggregate, float(alpha), gain_bounds
        self.packed = pack(scenarios, setup)
        self.scale = tail_count(self.packed.size, aggregate, alpha)  # per-flight bound = scale x bound
        self.last = None
        self.steps = 0  # particle-steps flown so far (every flight, pruned ones up to where they stopped)
        self.pruned_steps = 0  # ... of which by pruned flights
        self.pruned_flights = 0

    def __call__(self, gains: np.ndarray, bound: np.ndarray | None = None):
        fb = None if bound is None else np.asarray(bound, dtype=np.float64)[None, :] * self.scale
        res = simulate(None, gains, setup=self.setup, packed=self.packed, bound=fb, gain_bounds=self.gain_bounds)
        self.last = res
        steps = np.round(np.atleast_2d(res.t_end) / self.setup.sim.dt).astype(np.int64)
        stopped = np.atleast_2d(res.status) == PRUNED
        self.steps += int(steps.sum())
        self.pruned_steps += int(steps[stopped].sum())
        self.pruned_flights += int(stopped.sum())
        J = np.atleast_2d(res.J)
        obj = J[0] if self.packed.size == 1 else aggregate_costs(J, self.aggregate, self.alpha)
        if bound is None:
            return obj
        pruned = np.any(np.atleast_2d(res.status) == PRUNED, axis=0)
        return Bounded(values=obj, exact=~pruned)


def make_fitness(scenario, vehicle=None, control=None, planner=None, sim=None, gain_bounds=GAIN_BOUNDS, cost=None,
                 aggregate: str = "mean", alpha: float = 0.8, setup: Setup | None = None) -> Fitness:
    """The fitness of ``scenario`` (one Scenario or a sequence) with these settings (defaults: the dataclasses')."""
    if setup is None:
        defaults = Setup()
        setup = Setup(vehicle or defaults.vehicle, control or defaults.control, planner or defaults.planner,
                      sim or defaults.sim, cost or defaults.cost)
    return Fitness(scenario, setup, aggregate, alpha, gain_bounds)
