"""Variant name -> optimiser: the one place that knows every optimiser module.

``optimise(config, fitness, bounds, budget, rng, callback)`` runs any registered optimiser;
``make_config(name, **settings)`` builds a variant's config from a flat dict of settings
(the ``variant.*`` and ``pso.*`` config keys), keeping only the fields that optimiser has.
To add an optimiser: a module with a frozen config dataclass (with a ``variant`` field), an
ask/tell class (base.AskTell) and ``run(config, fitness, bounds, budget, rng, callback) ->
OptimResult`` that hands it to ``base.minimise`` (optionally a ``check_budget(config, budget)``
that the config layer calls before any job runs), and one entry below.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import numpy as np

from . import cmaes, de, ngopt, pso, sampling
from .base import Budget, Callback, Fitness, OptimResult, check_bounds


def _any_budget(config, budget: Budget) -> None:
    """Every budget works."""


class Entry(NamedTuple):
    config: type  # frozen dataclass with a ``variant`` field
    run: Callable[..., OptimResult]
    label: str  # for figures and tables
    in_paper: bool
    check_budget: Callable[[Any, Budget], None] = _any_budget  # ValueError if the budget cannot work
    # True: the trajectory does not depend on the total budget, so a run of K iterations is bitwise the
    # first K iterations of any longer run with the same seed (tests/optim/test_prefix.py); the budget
    # study then reads shorter budgets off one long run's convergence history
    budget_prefix: bool = False


REGISTRY: dict[str, Entry] = {
    "classic": Entry(pso.PSOConfig, pso.run, "classic PSO", True, budget_prefix=True),
    "tviw": Entry(pso.PSOConfig, pso.run, "PSO-TVIW", True),  # the w schedule spans the run
    "sapso": Entry(pso.PSOConfig, pso.run, "SAPSO", True, budget_prefix=True),
    "de": Entry(de.DEConfig, de.run, "DE (baseline)", False, de.check_budget, budget_prefix=True),
    "cmaes": Entry(cmaes.CMAESConfig, cmaes.run, "CMA-ES (baseline)", False, cmaes.check_budget, budget_prefix=True),
    "random": Entry(sampling.RandomConfig, sampling.run_random, "random search (baseline)", False, budget_prefix=True),
    "lhs": Entry(sampling.LHSConfig, sampling.run_lhs, "Latin hypercube (baseline)", False),  # one design per budget
    "ngopt": Entry(ngopt.NGOptConfig, ngopt.run, "NGOpt (baseline)", False, ngopt.check_budget),  # chooses by budget
}
VARIANTS = tuple(REGISTRY)


def entry(name: str) -> Entry:
    if name not in REGISTRY:
        raise ValueError(f"variant must be one of {VARIANTS}, got {name!r}")
    return REGISTRY[name]


def config_fields(name: str) -> tuple[str, ...]:
    """The settings (besides ``variant``) the optimiser of ``name`` takes."""
    return tuple(f.name for f in dataclasses.fields(entry(name).config) if f.name != "variant")


def make_config(name: str, **settings: Any):
    """The config of variant ``name`` from ``settings``; keys that optimiser does not have are ignored."""
    fields = config_fields(name)
    return entry(name).config(variant=name, **{k: v for k, v in settings.items() if k in fields})


def optimise(config, fitness: Fitness, bounds, budget: Budget, rng: np.random.Generator,
             callback: Callback | None = None) -> OptimResult:
    """Minimise ``fitness`` ((N, D) -> (N,)) over ``bounds`` ((D, 2)) within ``budget``.

    ``config``: a variant name (its default settings) or an optimiser config (e.g.
    ``pso.PSOConfig(variant="tviw")``).
    """
    if isinstance(config, str):
        config = make_config(config)
    name = getattr(config, "variant", None)
    if not dataclasses.is_dataclass(config) or name not in REGISTRY or not isinstance(config, entry(name).config):
        raise TypeError(f"config must be a variant name or an optimiser config of {VARIANTS}, got {config!r}")
    if not isinstance(budget, Budget):
        raise TypeError(f"budget must be an optim.base.Budget, got {type(budget).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    entry(name).check_budget(config, budget)
    return entry(name).run(config, fitness, check_bounds(bounds), budget, rng, callback)
