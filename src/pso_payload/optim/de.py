"""Differential-evolution baseline (``variant=de``, not in the paper) on the same budget and record as PSO.

``scipy.optimize.differential_evolution`` with ``vectorized=True`` (one fitness call per
generation; scipy hands the callable shape (D, S), transposed here to our (S, D)),
``updating="deferred"``, ``polish=False``, an initial population of exactly ``particles`` points
drawn from ``rng``, ``maxiter = iterations - 1`` and ``tol = atol = 0`` (no early stop unless the
population energies become exactly equal). Generation 0 (the initial population) plus
``iterations - 1`` generations of ``particles`` trial vectors give ``particles * iterations``
evaluations, counted by our own wrapper (scipy's ``nfev`` counts *calls* when vectorised).

Non-finite fitness is +inf for us (nan_policy) but is handed to scipy as the largest finite
float: scipy reads an all-inf population as "not evaluated yet" and would re-evaluate it,
breaking the one-call-per-generation budget. Float overflow warnings that this sentinel causes in
scipy's convergence test are silenced; the fitness itself runs under the caller's error state.

Per-iteration ``positions``/``fitness`` are the points the wrapper saw at each call (the trial
vectors, the analogue of the PSO's evaluated positions), not the selected population; w, c1, c2
and mean_abs_velocity are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Budget, Callback, Evaluator, Fitness, OptimResult, Trace


_WORST = np.finfo(float).max


class _FitnessError(Exception):
    """Carries an error out of scipy, which turns ValueError from the callable into RuntimeError."""


@dataclass(frozen=True)
class DEConfig:
    """scipy's DE with its defaults (best1bin, dithered mutation (0.5, 1), recombination 0.7)."""

    variant: str = "de"

    def __post_init__(self):
        if self.variant != "de":
            raise ValueError(f"variant must be 'de' for DEConfig, got {self.variant!r}")


def check_budget(config: DEConfig, budget: Budget) -> None:
    """scipy's DE needs a population of at least 5."""
    if budget.particles < 5:
        raise ValueError(f"particles must be >= 5 for variant 'de' (scipy), got {budget.particles}")


def run(config: DEConfig, fitness: Fitness, bounds: np.ndarray, budget: Budget, rng: np.random.Generator,
        callback: Callback | None = None) -> OptimResult:
    """scipy DE with a population of ``budget.particles`` for at most ``budget.iterations`` generations."""
    check_budget(config, budget)
    ev = Evaluator(fitness, budget)
    trace = Trace(budget, bounds, callback)
    best = {"cost": np.inf, "x": None}
    init = rng.uniform(bounds[:, 0], bounds[:, 1], size=(budget.particles, bounds.shape[0]))
    seed = int(rng.integers(2**63))
    caller_errstate = np.geterr()
    # Trial i competes with population member i (accepted if its energy <= the member's): its exact
    # value matters only up to that energy. The energies scipy holds: after the initial population,
    # the evaluated ones with the best swapped into slot 0 (scipy's _promote_lowest_energy); after
    # every generation, what scipy reports to the callback.
    targets = {"energies": None}

    def func(x_t: np.ndarray) -> np.ndarray:
        x = np.clip(np.atleast_2d(x_t).T, bounds[:, 0], bounds[:, 1])  # guards scipy's round-off
        k = ev.calls
        if k >= budget.iterations:  # defensive: scipy must not exceed the stated budget
            raise _FitnessError(f"DE asked for evaluation call {k + 1} > iterations={budget.iterations}")
        try:
            with np.errstate(**caller_errstate):
                raw, cost, exact = ev(x, bound=targets["energies"])
        except ValueError as exc:
            raise _FitnessError(str(exc)) from exc
        i = int(np.argmin(cost))
        if cost[i] < best["cost"]:
            best["cost"], best["x"] = float(cost[i]), x[i].copy()
        trace.record(k, x, raw, cost, best["cost"], ev.evaluations, exact=exact)
        energies = np.where(np.isinf(cost), _WORST, cost)
        if k == 0:
            e = energies.copy()
            lowest = int(np.argmin(e))
            e[[0, lowest]] = e[[lowest, 0]]
            targets["energies"] = e
        return energies

    def generation_done(intermediate_result):
        targets["energies"] = np.array(intermediate_result.population_energies, dtype=float)

    from scipy.optimize import differential_evolution  # here: scipy.optimize is slow to import (CLI start-up)

    try:
        with np.errstate(over="ignore", invalid="ignore"):
            differential_evolution(func, bounds, maxiter=budget.iterations - 1, init=init, rng=seed,
                                   vectorized=True, updating="deferred", polish=False, tol=0.0,
                                   atol=0.0, callback=generation_done)
    except _FitnessError as exc:
        raise (exc.__cause__ or ValueError(str(exc))) from None
    if best["x"] is None:  # every evaluation was non-finite: no information, report point 0
        best["x"] = init[0]
    # ev.calls < iterations only if DE converged early; the result holds the calls made
    return trace.result("de", best["x"], best["cost"], ev)
