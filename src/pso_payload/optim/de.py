"""Differential-evolution baseline (``variant=de``, not in the paper) on the same budget and record as PSO.

``scipy.optimize.differential_evolution`` with ``vectorized=True`` (one fitness call per
generation; scipy hands the callable shape (D, S), transposed here to our (S, D)),
``updating="deferred"``, ``polish=False``, an initial population of exactly ``particles`` points
drawn from ``rng``, ``maxiter = iterations - 1`` and ``tol = atol = 0`` (no early stop unless the
population energies become exactly equal). Generation 0 (the initial population) plus
``iterations - 1`` generations of ``particles`` trial vectors give ``particles * iterations``
evaluations, counted by our own wrapper (scipy's ``nfev`` counts *calls* when vectorised).

Ask/tell (base.minimise): scipy owns its generation loop and calls the objective, so it runs in a
helper thread whose objective hands each generation's trial vectors to ``ask`` and waits for the
energies ``tell`` sends back; one generation at a time, so a run is the same as scipy calling the
fitness itself. The fitness runs in the caller's thread (and under its numpy error state).

Non-finite fitness is +inf for us (nan_policy) but is handed to scipy as the largest finite
float: scipy reads an all-inf population as "not evaluated yet" and would re-evaluate it,
breaking the one-call-per-generation budget. Float overflow warnings that this sentinel causes in
scipy's convergence test are silenced (in scipy's thread only).

Per-iteration ``positions``/``fitness`` are the points the wrapper saw at each call (the trial
vectors, the analogue of the PSO's evaluated positions), not the selected population; w, c1, c2
and mean_abs_velocity are NaN.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass

import numpy as np

from .base import Ask, Budget, Callback, Fitness, OptimResult, minimise


_WORST = np.finfo(float).max


class _Closed(BaseException):
    """Ends scipy's run from inside its objective once the loop has ended (not an Exception: scipy lets it through)."""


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


class DESearch:
    """scipy's DE as an ask/tell optimiser (see the module docstring)."""

    info = None

    def __init__(self, bounds: np.ndarray, budget: Budget, rng: np.random.Generator):
        self.bounds = bounds
        init = rng.uniform(bounds[:, 0], bounds[:, 1], size=(budget.particles, bounds.shape[0]))
        seed = int(rng.integers(2**63))
        # Trial i competes with population member i (accepted if its energy <= the member's): its exact
        # value matters only up to that energy. The energies scipy holds: after the initial population,
        # the evaluated ones with the best swapped into slot 0 (scipy's _promote_lowest_energy); after
        # every generation, what scipy reports to the callback.
        self.energies = None
        self.to_caller, self.to_scipy = queue.SimpleQueue(), queue.SimpleQueue()
        self.message = None  # scipy's next message: ("ask", x), ("done", None) or ("error", exception)
        self.thread = threading.Thread(target=self._scipy, args=(init, seed, budget.iterations - 1), daemon=True)
        self.thread.start()

    def _scipy(self, init: np.ndarray, seed: int, maxiter: int) -> None:
        from scipy.optimize import differential_evolution  # here: scipy.optimize is slow to import (CLI start-up)

        try:
            with np.errstate(over="ignore", invalid="ignore"):
                differential_evolution(self._objective, self.bounds, maxiter=maxiter, init=init, rng=seed,
                                       vectorized=True, updating="deferred", polish=False, tol=0.0, atol=0.0,
                                       callback=self._generation_done)
            self.to_caller.put(("done", None))
        except _Closed:
            pass
        except BaseException as exc:  # noqa: BLE001 (handed to the caller's thread, raised there)
            self.to_caller.put(("error", exc))

    def _objective(self, x_t: np.ndarray) -> np.ndarray:
        x = np.clip(np.atleast_2d(x_t).T, self.bounds[:, 0], self.bounds[:, 1])  # guards scipy's round-off
        self.to_caller.put(("ask", x))
        energies = self.to_scipy.get()
        if energies is None:
            raise _Closed
        return energies

    def _generation_done(self, intermediate_result) -> None:
        self.energies = np.array(intermediate_result.population_energies, dtype=float)

    def stop(self) -> bool:
        if self.message is None:
            self.message = self.to_caller.get()
        kind, value = self.message
        if kind == "error":
            raise value
        return kind == "done"  # scipy stopped early only if the population energies became exactly equal

    def ask(self) -> Ask:
        x = self.message[1]
        self.message = None
        return Ask(x, self.energies)

    def tell(self, cost: np.ndarray, exact: np.ndarray) -> None:
        energies = np.where(np.isinf(cost), _WORST, cost)
        if self.energies is None:
            e = energies.copy()
            lowest = int(np.argmin(e))
            e[[0, lowest]] = e[[lowest, 0]]
            self.energies = e
        self.to_scipy.put(energies)

    def close(self) -> None:
        """End scipy's thread (it is waiting for energies if the loop ended first)."""
        if self.thread.is_alive():
            self.to_scipy.put(None)
            self.thread.join()


def run(config: DEConfig, fitness: Fitness, bounds: np.ndarray, budget: Budget, rng: np.random.Generator,
        callback: Callback | None = None) -> OptimResult:
    """scipy DE with a population of ``budget.particles`` for at most ``budget.iterations`` generations."""
    check_budget(config, budget)
    return minimise("de", DESearch(bounds, budget, rng), fitness, bounds, budget, callback)
