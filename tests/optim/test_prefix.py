"""The budget study's shortcut (conf/study/budget.yaml, ``split: budget``): for a variant with
``Entry.budget_prefix``, a run of K iterations is bitwise the first K iterations of a longer run with the same seed, so one
20,000-evaluation job gives the 500, 1,000, ... results as prefixes of its convergence history.
Checked on a cheap bounded fitness (pruning on, as in the pipeline) and for every variant: the
flag is True exactly where it holds (TVIW's schedule spans the run, LHS stratifies the whole
budget, NGOpt chooses its algorithm from the budget)."""

from __future__ import annotations

import numpy as np
import pytest

from pso_payload.optim.base import Budget, Evaluation
from pso_payload.optim.cmaes import CMAESConfig
from pso_payload.optim.registry import REGISTRY, VARIANTS, entry, optimise

BOX = np.array([[0.001, 1.0]] * 6)
NO_PRUNING = ("cmaes", "ngopt")  # they rank every candidate (docs/model.md §7)
PREFIX_FIELDS = ("positions", "fitness", "exact", "gbest", "mean_fitness", "best_fitness_iter", "w", "c1", "c2",
                 "mean_abs_velocity", "diversity")


def rugged(x):
    return np.sum((x - 0.3) ** 2, axis=1) + 0.05 * np.sin(20 * x).sum(axis=1) + 1.0


def bounded(x, bound=None):
    """``rugged`` that prunes like a closed-loop flight: above its bound, a lower bound between the two."""
    f = rugged(x)
    if bound is None:
        return f
    over = f > bound
    return Evaluation(values=np.where(over, bound + 0.5 * (f - bound), f), exact=~over)


bounded.accepts_bound = True


def budgets(variant):
    if variant == "ngopt":
        pytest.importorskip("nevergrad")
        # 24 evaluations: MetaModel (never fitted this small), 1020: CMA-ES. With an unchanged choice NGOpt's
        # run would be a prefix; but the choice follows the budget (test_ngopt_choice_follows_the_study_budgets)
        return Budget(particles=6, iterations=4), Budget(particles=6, iterations=170)
    return Budget(particles=8, iterations=12), Budget(particles=8, iterations=40)


def is_prefix(short, long) -> bool:
    k = len(short.gbest)
    return all(np.array_equal(getattr(short, n), getattr(long, n)[:k], equal_nan=True) for n in PREFIX_FIELDS)


@pytest.mark.parametrize("variant", VARIANTS)
def test_budget_prefix_flag_is_true_exactly_where_the_short_run_is_a_prefix(variant):
    small, large = budgets(variant)
    short = optimise(variant, bounded, BOX, small, np.random.default_rng(7))
    long = optimise(variant, bounded, BOX, large, np.random.default_rng(7))
    assert len(short.gbest) == small.iterations and len(long.gbest) == large.iterations
    # the variants that pass bounds did prune (so the pipeline's bounded fitness is covered); CMA-ES and NGOpt never do
    assert (~long.exact).any() == (variant not in NO_PRUNING)
    assert is_prefix(short, long) == entry(variant).budget_prefix
    if entry(variant).budget_prefix:
        assert short.best_fitness == long.gbest[small.iterations - 1]


@pytest.mark.parametrize("mode", ("ipop", "bipop"))
def test_cmaes_with_restarts_is_a_prefix_too(mode):
    flat_then_rugged = lambda x: np.round(rugged(x), 1)  # noqa: E731  (plateaus: pycma stops and restarts)
    cfg = CMAESConfig(restarts=5, restart_mode=mode)
    short = optimise(cfg, flat_then_rugged, BOX, Budget(4, 30), np.random.default_rng(1))
    long = optimise(cfg, flat_then_rugged, BOX, Budget(4, 90), np.random.default_rng(1))
    assert len(long.info["runs"]) > 1 and is_prefix(short, long)


def test_the_study_relies_on_these_variants():
    assert {v for v, e in REGISTRY.items() if e.budget_prefix} == {"classic", "sapso", "de", "cmaes", "random"}


def test_ngopt_choice_follows_the_study_budgets():
    pytest.importorskip("nevergrad")
    from pso_payload.optim.ngopt import choice_for

    choices = [choice_for(6, Budget(50, k))[0] for k in (100, 200, 400)]  # 5,000 / 10,000 / 20,000 evaluations
    assert len(set(choices)) == 3 and all("Portfolio" in c for c in choices)  # a portfolio of 8, 11, 15 CMA-ES
