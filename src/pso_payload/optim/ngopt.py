"""Nevergrad NGOpt baseline (``variant=ngopt``, not in the paper; extra ``pip install pso-payload[nevergrad]``).

``nevergrad.optimizers.NGOpt(parametrization=Array(shape=(D,), lower=low, upper=high),
budget=particles * iterations, num_workers=particles)``, batched ask/tell: every iteration asks
``particles`` candidates, evaluates them in one fitness call and tells every loss. NGOpt picks
its algorithm from the dimension, the budget and num_workers when it is built; that choice is
``OptimResult.info["choice"]`` (the tree of the optimisers it delegates to, read from the public
``optim``/``optims`` attributes), e.g. at D = 6, 50 workers: ``MetaModel`` below 5000
evaluations, a portfolio of NGOpt14 (each CMA-ES) from 5000 on.

Bounds: the Array's bounds (nevergrad's default "bouncing" at most once, then clipping) keep
every candidate inside the box; the points are clipped again against round-off. Seeding:
nevergrad draws from the parametrization's ``numpy.random.RandomState``; it is set to
``RandomState(s)`` with ``s`` drawn from the Generator passed in before anything is asked. Losses
that are not finite are told as 5e20, the value nevergrad itself clips them to (with a warning).
No pruning: NGOpt's algorithms (CMA-ES, DE, surrogate models) use the values of every candidate.

Known incompatibility: nevergrad <= 1.0.12's MetaModel calls ``float()`` on a one-element array,
which numpy >= 2.4 refuses (TypeError, raised only once its quadratic surrogate fits the data,
so in the middle of a run). When NGOpt's choice contains MetaModel, the budget exceeds the points
MetaModel needs before its first fit (D(D-1)/2 + 2D + 1 = 28 at D = 6) and the installed
versions fail :func:`metamodel_works` (a 30-evaluation probe), ``run`` refuses before the first
evaluation with a ValueError that says which budgets work (:func:`choice_for` tells in advance).
"""

from __future__ import annotations

import functools
import warnings
from collections import Counter
from dataclasses import dataclass

import numpy as np

from .base import Ask, Budget, Callback, Fitness, OptimResult, check_choice, minimise

WORST_LOSS = 5.0e20  # what nevergrad clips non-finite or huge losses to
EXTRA_HINT = "install the extra: pip install 'pso-payload[nevergrad]' (or pip install nevergrad)"


@dataclass(frozen=True)
class NGOptConfig:
    """Nevergrad's NGOpt with num_workers = budget.particles (no settings)."""

    variant: str = "ngopt"

    def __post_init__(self):
        check_choice("variant", self.variant, ("ngopt",))


def import_nevergrad():
    """The nevergrad module, or ImportError naming the extra."""
    try:
        import nevergrad
    except ImportError as exc:
        raise ImportError(f"variant 'ngopt' needs nevergrad, which is not installed: {EXTRA_HINT}") from exc
    return nevergrad


def check_budget(config: NGOptConfig, budget: Budget) -> None:
    """Fail before any job runs if nevergrad is missing (ValueError naming the extra)."""
    try:
        import_nevergrad()
    except ImportError as exc:
        raise ValueError(f"variant must be one of the installed optimisers: {exc}") from None


def _children(o) -> list:
    subs = list(getattr(o, "optims", None) or [])
    if not subs:
        try:
            sub = getattr(o, "optim", None)
        except Exception:  # noqa: BLE001 (a property that cannot build its optimiser here)
            sub = None
        subs = [sub] if sub is not None and sub is not o else []
    return subs


def describe(o) -> str:
    """Compact tree of the optimisers ``o`` delegates to, e.g. ``NGOpt > Portfolio[8 x NGOpt14 > CMA > CMAbounded]``."""
    name = getattr(o, "name", "") or type(o).__name__
    if len(name) > 30 or "(" in name:
        name = type(o).__name__.lstrip("_")
    subs = [describe(s) for s in _children(o)]
    if not subs:
        return name
    if len(subs) == 1:
        return f"{name} > {subs[0]}"
    return f"{name}[" + ", ".join(f"{n} x {s}" if n > 1 else s for s, n in Counter(subs).items()) + "]"


def build(bounds: np.ndarray, budget: Budget, seed: int):
    """The seeded NGOpt instance of a run."""
    ng = import_nevergrad()
    param = ng.p.Array(shape=(bounds.shape[0],), lower=bounds[:, 0], upper=bounds[:, 1])
    param.random_state = np.random.RandomState(seed)
    return ng.optimizers.NGOpt(parametrization=param, budget=budget.evaluations, num_workers=budget.particles)


@functools.lru_cache(maxsize=1)
def metamodel_works() -> bool:
    """Whether nevergrad's MetaModel survives a 30-evaluation run on a 2-D sphere with this numpy."""
    ng = import_nevergrad()
    state = np.random.get_state()  # MetaModel's inner optimisers seed themselves from the global state
    try:
        param = ng.p.Array(shape=(2,), lower=-1.0, upper=1.0)
        param.random_state = np.random.RandomState(0)
        opt = ng.optimizers.registry["MetaModel"](parametrization=param, budget=30)
        for _ in range(30):
            cand = opt.ask()
            opt.tell(cand, float(np.sum((cand.value - 0.2) ** 2)))
        return True
    except TypeError:
        return False
    finally:
        np.random.set_state(state)


def metamodel_sample_size(d: int) -> int:
    """Points MetaModel needs before it first fits its quadratic surrogate (nevergrad's rule)."""
    return d * (d - 1) // 2 + 2 * d + 1


def unusable_reason(choice: str, budget: Budget, d: int) -> str | None:
    """Why NGOpt's ``choice`` cannot run here, or None: MetaModel fails once it fits its surrogate
    (after :func:`metamodel_sample_size` points) if :func:`metamodel_works` is False."""
    if "MetaModel" not in choice or budget.evaluations <= metamodel_sample_size(d) or metamodel_works():
        return None
    import nevergrad

    return (f"variant 'ngopt': with {budget.evaluations} evaluations and num_workers = particles = "
            f"{budget.particles} in {d} dimensions, NGOpt chooses {choice!r}; nevergrad {nevergrad.__version__}'s "
            f"MetaModel fails with numpy {np.__version__} (float() of a one-element array) once it has "
            f"{metamodel_sample_size(d)} points. Use a budget (budget.particles x budget.iterations) at which NGOpt picks "
            f"another algorithm (D = 6, 50 particles: >= 5000 evaluations), at most {metamodel_sample_size(d)} "
            "evaluations, or numpy < 2.4")


def choice_for(d: int, budget: Budget) -> tuple[str, str | None]:
    """(NGOpt's choice, why it cannot run or None) for a D-dimensional box and ``budget``, without running it."""
    opt = build(np.array([[0.0, 1.0]] * d), budget, 0)
    choice = describe(opt)
    return choice, unusable_reason(choice, budget, d)


class NGOptSearch:
    """A seeded NGOpt as an ask/tell optimiser (base.minimise): ``particles`` candidates per ask."""

    def __init__(self, bounds: np.ndarray, budget: Budget, seed: int):
        self.bounds, self.particles = bounds, budget.particles
        self.opt = build(bounds, budget, seed)
        self.choice = describe(self.opt)
        self.info = {"choice": self.choice, "seed": seed, "num_workers": budget.particles, "budget": budget.evaluations}
        self.cands = []

    def stop(self) -> bool:
        return False

    def ask(self) -> Ask:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # nevergrad's and pycma's informational warnings
            self.cands = [self.opt.ask() for _ in range(self.particles)]
        return Ask(np.clip(np.array([c.value for c in self.cands], dtype=float), self.bounds[:, 0], self.bounds[:, 1]))

    def tell(self, cost: np.ndarray, exact: np.ndarray) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for c, value in zip(self.cands, cost):
                self.opt.tell(c, float(value) if value < WORST_LOSS else WORST_LOSS)


def run(config: NGOptConfig, fitness: Fitness, bounds: np.ndarray, budget: Budget, rng: np.random.Generator,
        callback: Callback | None = None) -> OptimResult:
    """NGOpt for ``budget.iterations`` batched ask/tell rounds of ``budget.particles`` candidates."""
    check_budget(config, budget)
    search = NGOptSearch(bounds, budget, int(rng.integers(2**32)))
    reason = unusable_reason(search.choice, budget, bounds.shape[0])
    if reason:
        raise ValueError(reason)
    return minimise("ngopt", search, fitness, bounds, budget, callback)
