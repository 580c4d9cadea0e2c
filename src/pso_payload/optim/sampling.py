"""Sampling baselines (not in the paper): uniform random search (``variant=random``) and a Latin
hypercube (``variant=lhs``) of the whole budget, evaluated in batches of ``budget.particles``.

random: batch k is ``rng.uniform(low, high, size=(particles, D))``, drawn when it is evaluated;
``iterations`` batches are therefore the first ``particles * iterations`` rows of one
``rng.uniform(low, high, size=(M, D))`` draw for any M >= that (numpy fills C order): a longer
run contains the shorter ones as prefixes.

lhs: one ``scipy.stats.qmc.LatinHypercube(d=D, scramble=True, rng=rng)`` design of
``particles * iterations`` points (scaled to the box with ``qmc.scale``), evaluated in its row
order, ``particles`` rows per call. One design of the whole budget stratifies every
coordinate into ``particles * iterations`` equal intervals with one point each, which is what
a Latin hypercube is for; one design per batch would stratify each batch of 50 only, and the
batches would overlap like independent random draws. The cost: a run of budget B is not a prefix
of a run of budget 4B (that design's first B rows are not a Latin hypercube of B points), so
budgets need separate runs. scipy's rows come in random order, so every batch is spread over
the box.

Both keep the best point found (strict improvement) and pass pruning bounds: every point of a
batch gets the best exact value found before that batch (none for the first batch), because a
point can only matter if it beats the best so far; a lower bound above that cannot. ``gbest``
and the best point are therefore the same with and without pruning
(``tests/optim/test_pruning.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .base import Ask, Budget, Callback, Fitness, OptimResult, check_choice, minimise


@dataclass(frozen=True)
class RandomConfig:
    """Uniform random search in the box (no settings)."""

    variant: str = "random"

    def __post_init__(self):
        check_choice("variant", self.variant, ("random",))


@dataclass(frozen=True)
class LHSConfig:
    """One scrambled Latin hypercube of particles x iterations points (no settings)."""

    variant: str = "lhs"

    def __post_init__(self):
        check_choice("variant", self.variant, ("lhs",))


def lhs_design(bounds: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """A scrambled Latin hypercube of ``n`` points in the box, seeded by ``rng`` (scipy's sampler)."""
    from scipy.stats import qmc

    unit = qmc.LatinHypercube(d=bounds.shape[0], scramble=True, rng=rng).random(n)
    return np.clip(qmc.scale(unit, bounds[:, 0], bounds[:, 1]), bounds[:, 0], bounds[:, 1])


class Sampler:
    """Batches ``batches(k)`` as an ask/tell optimiser (base.minimise); every point of a batch is
    bounded by the best exact value told so far (none before the first finite one)."""

    info = None

    def __init__(self, batches: Callable[[int], np.ndarray]):
        self.batches, self.k, self.best = batches, 0, math.inf

    def stop(self) -> bool:
        return False

    def ask(self) -> Ask:
        x = self.batches(self.k)
        return Ask(x, None if self.best == math.inf else np.full(len(x), self.best))

    def tell(self, cost: np.ndarray, exact: np.ndarray) -> None:
        self.best = min(self.best, float(np.min(cost, where=exact, initial=math.inf)))
        self.k += 1


def run_random(config: RandomConfig, fitness: Fitness, bounds: np.ndarray, budget: Budget,
               rng: np.random.Generator, callback: Callback | None = None) -> OptimResult:
    """``budget.iterations`` batches of ``budget.particles`` uniform points."""
    low, high = bounds[:, 0], bounds[:, 1]
    shape = (budget.particles, bounds.shape[0])
    return minimise("random", Sampler(lambda k: np.clip(rng.uniform(low, high, size=shape), low, high)), fitness,
                    bounds, budget, callback)


def run_lhs(config: LHSConfig, fitness: Fitness, bounds: np.ndarray, budget: Budget,
            rng: np.random.Generator, callback: Callback | None = None) -> OptimResult:
    """One Latin hypercube of ``budget.evaluations`` points, ``budget.particles`` rows per call."""
    design = lhs_design(bounds, budget.evaluations, rng)
    n = budget.particles
    return minimise("lhs", Sampler(lambda k: design[k * n:(k + 1) * n]), fitness, bounds, budget, callback)
