"""The optimisers' common interface: batched fitness, budget, result and trace types.

An optimiser minimises ``fitness(X) -> (N,)`` over a box ``bounds`` (D, 2) and knows nothing
about quadrotors. Every one takes the same arguments (its config, the fitness, the bounds, a
:class:`Budget`, a seeded ``numpy.random.Generator`` and an optional per-iteration callback)
and returns an :class:`OptimResult`. Every optimiser is an ask/tell object (:class:`AskTell`,
pycma's interface: ``stop()``, ``ask()`` -> an :class:`Ask` batch, ``tell(cost, exact)``) driven by
one loop, :func:`minimise`: it owns the :class:`Evaluator` (one fitness call per batch, shape
check, non-finite policy, counting and timing), the best point found (strict improvement), the
:class:`Trace` (the per-iteration history) and the fallback when no value was finite, so the job,
the Parquet tables, the recording and the report treat every optimiser alike.

Iteration convention: iteration k is the k-th fitness call, one batch of ``particles`` points
(iteration 0 = the initial population). ``Budget(particles, iterations)`` allows exactly
``particles * iterations`` evaluations in ``iterations`` calls; per-iteration arrays have one row
per call made.

Bounded evaluation (pruning). An optimiser may pass ``bound`` (N,) with a batch: it only needs a
point's exact value if the value is <= its bound (e.g. a PSO particle's personal best). A fitness
that supports this (attribute ``accepts_bound = True``) may stop early and return an
:class:`Evaluation` (or any object with ``values`` and ``exact``) whose ``exact`` mask is False where the value is only a lower bound known to
exceed the bound; the optimiser's decisions are then the same as with exact values. Lower bounds
are recorded and flagged (``OptimResult.exact``), never used as exact values in a statistic.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, NamedTuple, Protocol

import numpy as np

NAN_POLICIES = ("worst", "raise")
NO_COEFFICIENTS = (np.nan, np.nan, np.nan)  # w, c1, c2 of an optimiser that has none

Fitness = Callable[[np.ndarray], np.ndarray]


class Callback(Protocol):
    def __call__(self, iteration: int, record: "IterationRecord") -> object: ...


@dataclass(frozen=True)
class Evaluation:
    """A bounded fitness's answer: ``values`` (N,) and ``exact`` (N,) bool (False = a lower bound > bound)."""

    values: np.ndarray
    exact: np.ndarray


def check_choice(name, value, allowed):
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")


def check_real(name, value, low, high, low_open=False, high_open=False):
    """A finite real in [low, high] (open ends as asked), else ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    bad = value <= low if low_open else value < low
    bad |= value >= high if high_open else value > high
    if bad:
        lo, hi = ("(" if low_open else "[") + f"{low}", f"{high}" + (")" if high_open else "]")
        raise ValueError(f"{name} must lie in {lo}, {hi}, got {value!r}")


def check_count(name, value, low=1):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")


@dataclass(frozen=True)
class Budget:
    """How the fitness may be called: ``iterations`` calls of ``particles`` points each.

    ``nan_policy``: "worst" (a non-finite value counts as +inf, is counted, never becomes best)
    or "raise" (ValueError on the first one).
    """

    particles: int = 50
    iterations: int = 100
    nan_policy: str = "worst"
    pruning: bool = True  # pass bounds to a fitness that accepts them, where the optimiser's decisions stay exact

    def __post_init__(self):
        check_count("particles", self.particles)
        check_count("iterations", self.iterations)
        check_choice("nan_policy", self.nan_policy, NAN_POLICIES)
        if not isinstance(self.pruning, (bool, np.bool_)):
            raise ValueError(f"pruning must be true or false, got {self.pruning!r}")

    @property
    def evaluations(self) -> int:
        return self.particles * self.iterations


@dataclass(frozen=True)
class IterationRecord:
    """What ``callback(iteration, record)`` receives after every fitness call."""

    iteration: int
    evaluations: int
    gbest: float
    best_fitness_iter: float
    mean_fitness: float
    pruned: int
    w: float
    c1: float
    c2: float
    diversity: float


@dataclass
class OptimResult:
    """Plain record of one run. Arrays indexed by iteration k = 0..K-1 (see module docstring)."""

    variant: str
    best_position: np.ndarray  # (D,)
    best_fitness: float
    evaluations: int
    gbest: np.ndarray  # (K,) best cost found up to and including iteration k
    mean_fitness: np.ndarray  # (K,) mean of the finite exact fitness values of iteration k
    best_fitness_iter: np.ndarray  # (K,) the batch's best exact value at iteration k
    w: np.ndarray  # (K,) PSO coefficients of the step that produced iteration k (NaN otherwise)
    c1: np.ndarray
    c2: np.ndarray
    mean_abs_velocity: np.ndarray  # (K,) eq (22) V-bar (PSO; NaN otherwise)
    diversity: np.ndarray  # (K,) mean |x_i - centroid| / |high - low| (bounds' diagonal)
    positions: np.ndarray  # (K, N, D) evaluated points
    fitness: np.ndarray  # (K, N) values as returned (NaN kept; treated as +inf internally)
    exact: np.ndarray  # (K, N) bool: False where ``fitness`` is only a lower bound (a pruned flight)
    fitness_time: float  # seconds inside the fitness function
    optimiser_time: float  # seconds in the optimiser's own code (excludes fitness and callback)
    nan_count: int  # number of non-finite fitness values seen
    info: dict | None = None  # optimiser-specific facts (e.g. the algorithm NGOpt chose)

    @property
    def pruned(self) -> np.ndarray:
        """(K,) number of lower-bound (pruned) evaluations per iteration."""
        return np.sum(~self.exact, axis=1)


def check_bounds(bounds) -> np.ndarray:
    """Validate a (D, 2) [low, high] box and return it as float array."""
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ValueError(f"bounds must have shape (D, 2) [low, high], got {b.shape}")
    if not np.all(np.isfinite(b)):
        raise ValueError("bounds must be finite")
    bad = np.flatnonzero(b[:, 0] >= b[:, 1])
    if bad.size:
        raise ValueError(f"bounds: low must be < high, violated in dimension(s) {bad.tolist()}")
    return b


class Evaluator:
    """Calls the fitness once per batch, checks the shape, applies nan_policy, keeps time and counts.

    ``bound`` (N,) is passed on only if ``budget.pruning`` and the fitness ``accepts_bound``.
    """

    def __init__(self, fitness: Fitness, budget: Budget):
        self.fitness, self.budget = fitness, budget
        self.bounded = bool(budget.pruning and getattr(fitness, "accepts_bound", False))
        self.calls = self.evaluations = self.nan_count = 0
        self.seconds = 0.0

    def __call__(self, x: np.ndarray, bound: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(raw values, costs with non-finite -> +inf, exact mask) of the points ``x`` (N, D)."""
        if self.calls >= self.budget.iterations:
            raise RuntimeError(f"fitness call {self.calls + 1} exceeds the budget of {self.budget.iterations} calls")
        t0 = time.perf_counter()
        if self.bounded and bound is not None:
            out = self.fitness(x.copy(), bound=np.asarray(bound, dtype=float).copy())
        else:
            out = self.fitness(x.copy())
        self.seconds += time.perf_counter() - t0
        n = x.shape[0]
        if hasattr(out, "exact") and hasattr(out, "values"):  # an Evaluation, or any object of that shape
            raw, exact = np.asarray(out.values, dtype=float), np.asarray(out.exact, dtype=bool)
        else:
            raw = np.asarray(out, dtype=float)
            exact = None
        if raw.shape != (n,) or (exact is not None and exact.shape != raw.shape):
            raise ValueError(f"fitness must return shape ({n},) for a batch of shape "
                             f"{x.shape}, got {raw.shape}")
        if exact is None:
            exact = np.ones(n, dtype=bool)
        elif bound is not None and not exact.all() and np.any(~exact & ~(raw > np.asarray(bound, dtype=float))):
            raise ValueError("fitness returned a lower bound that does not exceed its bound")
        finite = np.isfinite(raw)
        bad = 0 if finite.all() else n - int(np.count_nonzero(finite))
        if bad and self.budget.nan_policy == "raise":
            raise ValueError(f"fitness returned {bad} non-finite value(s) (nan_policy='raise')")
        self.calls += 1
        self.evaluations += n
        self.nan_count += bad
        return raw, np.where(finite, raw, np.inf) if bad else raw.copy(), exact


class Trace:
    """Per-iteration history shared by every optimiser."""

    def __init__(self, budget: Budget, bounds: np.ndarray, callback: Callback | None):
        k, n, d = budget.iterations, budget.particles, bounds.shape[0]
        self.bounds, self.callback, self.callback_seconds = bounds, callback, 0.0
        self.t_start = time.perf_counter()
        self.diag = float(np.linalg.norm(bounds[:, 1] - bounds[:, 0]))
        self.cols = {name: np.full(k, np.nan) for name in
                     ("gbest", "mean_fitness", "best_fitness_iter", "w", "c1", "c2",
                      "mean_abs_velocity", "diversity")}
        self.positions = np.full((k, n, d), np.nan)
        self.fitness = np.full((k, n), np.nan)
        self.exact = np.ones((k, n), dtype=bool)
        self.calls = 0

    def record(self, k, x, raw, cost, gbest, evaluations, coeffs=NO_COEFFICIENTS, velocity=None, exact=None):
        # the means are numpy's (add.reduce, then / count: bitwise np.mean), without its per-call overhead
        c = self.cols
        n = raw.size
        if exact is None:
            exact = np.ones(n, dtype=bool)
        everything = exact.all()
        finite = np.isfinite(raw)
        if not everything:
            finite &= exact
        m = int(np.count_nonzero(finite))
        c["gbest"][k] = gbest
        c["mean_fitness"][k] = (np.add.reduce(raw) if m == n else np.add.reduce(raw[finite])) / m if m else np.nan
        c["best_fitness_iter"][k] = cost.min() if everything else cost[exact].min() if exact.any() else np.nan
        c["w"][k], c["c1"][k], c["c2"][k] = coeffs
        if velocity is not None:
            c["mean_abs_velocity"][k] = np.add.reduce(np.abs(velocity), axis=None) / velocity.size
        d = x - np.add.reduce(x, axis=0) / len(x)
        c["diversity"][k] = np.add.reduce(np.sqrt(np.add.reduce(d * d, axis=1))) / len(x) / self.diag  # mean |x_i - centroid|
        self.positions[k], self.fitness[k], self.exact[k] = x, raw, exact
        self.calls = max(self.calls, k + 1)
        if self.callback is not None:
            t0 = time.perf_counter()
            self.callback(k, IterationRecord(k, evaluations, float(gbest), float(c["best_fitness_iter"][k]),
                                             float(c["mean_fitness"][k]), int(np.sum(~exact)), *map(float, coeffs),
                                             float(c["diversity"][k])))
            self.callback_seconds += time.perf_counter() - t0

    def result(self, variant, best_position, best_fitness, ev: Evaluator, info: dict | None = None) -> OptimResult:
        """The run's OptimResult; the history is cut to the calls actually made (an optimiser may stop early)."""
        k = self.calls
        wall = time.perf_counter() - self.t_start
        return OptimResult(variant=variant, best_position=np.asarray(best_position, dtype=float),
                           best_fitness=float(best_fitness), evaluations=ev.evaluations,
                           **{name: col[:k] for name, col in self.cols.items()},
                           positions=self.positions[:k], fitness=self.fitness[:k], exact=self.exact[:k],
                           fitness_time=ev.seconds,
                           optimiser_time=max(wall - ev.seconds - self.callback_seconds, 0.0),
                           nan_count=ev.nan_count, info=info)


class Ask(NamedTuple):
    """One batch an optimiser asks to be evaluated: points ``x`` (N, D) in the box, the pruning
    ``bound`` (N,) or None, and what the trace records with it (PSO: the step's (w, c1, c2) and the
    velocity that moved the swarm there)."""

    x: np.ndarray
    bound: np.ndarray | None = None
    coefficients: tuple = NO_COEFFICIENTS
    velocity: np.ndarray | None = None


class AskTell(Protocol):
    """An optimiser as :func:`minimise` drives it (pycma's interface).

    ``stop()``: True when it has nothing more to ask within the budget (asked before every batch);
    ``ask()``: the next batch; ``tell(cost, exact)``: that batch's costs (non-finite -> +inf) and
    exact mask; ``info``: optimiser-specific facts for the result (None if none). An optimiser that
    holds resources has ``close()``, called once the loop ends, also on an error.
    """

    info: dict | None

    def stop(self) -> bool: ...

    def ask(self) -> Ask: ...

    def tell(self, cost: np.ndarray, exact: np.ndarray) -> None: ...


def minimise(variant: str, optimiser: AskTell, fitness: Fitness, bounds: np.ndarray, budget: Budget,
             callback: Callback | None = None) -> OptimResult:
    """Drive ``optimiser`` for at most ``budget.iterations`` batches: evaluate each, keep the best point
    (strict improvement on the non-finite-as-inf cost), record the trace, tell the costs.

    If no value was ever finite, the best point is the first one evaluated (no information).
    """
    best_cost, best_x = math.inf, None
    try:
        ev = Evaluator(fitness, budget)
        trace = Trace(budget, bounds, callback)
        while ev.calls < budget.iterations and not optimiser.stop():
            a = optimiser.ask()
            raw, cost, exact = ev(a.x, bound=a.bound)
            i = int(np.argmin(cost))
            if cost[i] < best_cost:
                best_cost, best_x = float(cost[i]), a.x[i].copy()
            trace.record(ev.calls - 1, a.x, raw, cost, best_cost, ev.evaluations, a.coefficients, a.velocity, exact)
            optimiser.tell(cost, exact)
    finally:
        close = getattr(optimiser, "close", None)
        if close is not None:
            close()
    if best_x is None:
        best_x = trace.positions[0, 0].copy()
    return trace.result(variant, best_x, best_cost, ev, info=optimiser.info)
