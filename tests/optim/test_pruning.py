"""Bounded evaluation (pruning, optim/base.py): the optimisers' decisions do not change.

A synthetic bounded fitness returns, wherever its exact value exceeds the bound it was given, a
lower bound strictly between the two (as a pruned flight does). Every optimiser that passes
bounds must then follow exactly the trajectory it follows with exact values: a bound that is too
low (an optimiser passing the wrong threshold) lets a lower bound win a comparison it should
lose, and the trajectories part.
"""

from __future__ import annotations

import numpy as np
import pytest

from pso_payload.optim.base import Budget, Evaluation
from pso_payload.optim.registry import optimise

BOX = np.array([[0.001, 1.0]] * 6)
PRUNING = ("classic", "tviw", "sapso", "de", "random", "lhs")


def rugged(x):
    return np.sum((x - 0.3) ** 2, axis=1) + 0.05 * np.sin(20 * x).sum(axis=1) + 1.0


class Bounded:
    """``rugged`` with bounds: a value above its bound comes back as a lower bound between the two."""

    accepts_bound = True

    def __init__(self):
        self.bounds_seen = []

    def __call__(self, x, bound=None):
        f = rugged(x)
        if bound is None:
            return f
        self.bounds_seen.append(bound.copy())
        over = f > bound
        lower = np.where(over, bound + 0.5 * (f - bound), f)
        return Evaluation(values=lower, exact=~over)


def run(variant, fitness, pruning, seed=3):
    return optimise(variant, fitness, BOX, Budget(particles=16, iterations=25, pruning=pruning),
                    np.random.default_rng(seed))


@pytest.mark.parametrize("variant", PRUNING)
def test_pruning_does_not_change_the_optimisers_decisions(variant):
    exact = run(variant, rugged, pruning=True)  # a fitness without bounds: always exact
    fit = Bounded()
    pruned = run(variant, fit, pruning=True)
    for name in ("positions", "gbest", "w", "c1", "c2", "mean_abs_velocity", "diversity", "best_position"):
        assert np.array_equal(getattr(exact, name), getattr(pruned, name), equal_nan=True), name
    assert pruned.best_fitness == exact.best_fitness
    assert (~pruned.exact).sum() > 0, "nothing was pruned: the test proves nothing"
    assert np.all(exact.exact)
    # lower bounds are flagged and never above the exact value
    lb = ~pruned.exact
    assert np.all(pruned.fitness[lb] < exact.fitness[lb]) and np.array_equal(pruned.fitness[~lb], exact.fitness[~lb])
    # statistics use exact values only
    for k in range(len(pruned.gbest)):
        e = pruned.exact[k]
        if e.any():
            assert pruned.mean_fitness[k] == pytest.approx(pruned.fitness[k][e].mean())
            assert pruned.best_fitness_iter[k] == pruned.fitness[k][e].min()
    assert np.array_equal(pruned.pruned, (~pruned.exact).sum(axis=1))


@pytest.mark.parametrize("variant", PRUNING)
def test_pruning_off_passes_no_bounds(variant):
    fit = Bounded()
    r = run(variant, fit, pruning=False)
    assert fit.bounds_seen == [] and np.all(r.exact)


def test_a_lower_bound_below_its_bound_is_refused():
    class Liar(Bounded):
        def __call__(self, x, bound=None):
            f = rugged(x)
            return Evaluation(values=f, exact=np.zeros(len(f), bool)) if bound is not None else f

    with pytest.raises(ValueError, match="lower bound that does not exceed its bound"):
        run("classic", Liar(), pruning=True)


def test_pso_bounds_are_the_personal_bests():
    fit = Bounded()
    r = run("classic", fit, pruning=True)
    pbest = np.minimum.accumulate(np.where(r.exact, r.fitness, np.inf), axis=0)
    assert len(fit.bounds_seen) == len(r.gbest) - 1
    for k, b in enumerate(fit.bounds_seen, start=1):
        np.testing.assert_array_equal(b, pbest[k - 1])
