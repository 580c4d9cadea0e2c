"""Particle swarm optimisers of §III.A.2 (eqs 20-23): classic PSO, PSO-TVIW, SAPSO, plus a DE baseline.

The optimiser knows nothing about quadrotors: it minimises ``fitness(X) -> (N,)`` over a box.
Style follows the PySwarms backend: a plain ``Swarm`` record and one pure function per operator;
all randomness comes from the ``numpy.random.Generator`` passed in. Choices the paper leaves
open are recorded in docs/model.md (section 7).

Iteration convention: iteration 0 evaluates the initial swarm; every later iteration applies one
velocity/position step (eqs 20-21) and evaluates the moved swarm. ``iterations=K`` therefore
means K fitness calls, K-1 steps and exactly ``particles*K`` evaluations; per-iteration arrays
have length K. Row k of ``w, c1, c2`` holds the coefficients of the step that produced
iteration k (row 0 is NaN: no step produced the initial swarm).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

VARIANTS = ("classic", "tviw", "sapso", "de")
TVIW_SCHEDULES = ("decreasing", "printed")
BOUNDARIES = ("clip", "reflect", "random")
NAN_POLICIES = ("worst", "raise")

Fitness = Callable[[np.ndarray], np.ndarray]


def _choice(name, value, allowed):
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")


def _real(name, value, low, high, low_open=False, high_open=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    bad = value <= low if low_open else value < low
    bad |= value >= high if high_open else value > high
    if bad:
        lo, hi = ("(" if low_open else "[") + f"{low}", f"{high}" + (")" if high_open else "]")
        raise ValueError(f"{name} must lie in {lo}, {hi}, got {value!r}")


@dataclass(frozen=True)
class PSOConfig:
    """Optimiser settings; defaults are the paper's §IV values (50 particles, 100 iterations)."""

    variant: str = "classic"
    particles: int = 50
    iterations: int = 100
    w: float = 0.6  # classic inertia weight (§IV)
    w_min: float = 0.5  # TVIW / SAPSO range (§IV: w in [0.5, 0.9])
    w_max: float = 0.9
    c1: float = 2.0  # classic and TVIW acceleration coefficients (§IV: c1 = c2 = 2)
    c2: float = 2.0
    alpha: float = 4.0  # SAPSO c1 + c2 = alpha; 4 keeps the classic sum
    tviw_schedule: str = "decreasing"  # "printed" = eq as printed, w rises w_min -> w_max
    v_max_fraction: float = 0.2  # v_max_j = fraction * (high_j - low_j)
    boundary: str = "clip"  # clip (+ zero that velocity), reflect, random
    nan_policy: str = "worst"  # non-finite fitness -> +inf and counted; "raise" -> ValueError

    def __post_init__(self):
        _choice("variant", self.variant, VARIANTS)
        for name in ("particles", "iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name} must be a positive integer (>= 1), got {value!r}")
        if self.variant == "de" and self.particles < 5:
            raise ValueError(f"particles must be >= 5 for variant 'de' (scipy), got {self.particles}")
        _real("w_min", self.w_min, 0.0, 1.2)
        _real("w_max", self.w_max, 0.0, 1.2)
        if not self.w_min < self.w_max:
            raise ValueError(f"w_min must be < w_max (0 <= w_min < w_max <= 1.2), got {self.w_min}, {self.w_max}")
        _real("w", self.w, 0.0, 1.2)
        _real("c1", self.c1, 0.0, math.inf)
        _real("c2", self.c2, 0.0, math.inf)
        _real("alpha", self.alpha, 0.0, math.inf, low_open=True)
        _real("v_max_fraction", self.v_max_fraction, 0.0, 1.0, low_open=True)
        _choice("tviw_schedule", self.tviw_schedule, TVIW_SCHEDULES)
        _choice("boundary", self.boundary, BOUNDARIES)
        _choice("nan_policy", self.nan_policy, NAN_POLICIES)


@dataclass(frozen=True)
class Swarm:
    """State of one swarm: positions/velocities (N, D), personal and global bests, search box (D, 2)."""

    position: np.ndarray
    velocity: np.ndarray
    pbest_pos: np.ndarray
    pbest_cost: np.ndarray
    gbest_pos: np.ndarray
    gbest_cost: float
    bounds: np.ndarray


@dataclass(frozen=True)
class IterationRecord:
    """What ``callback(iteration, record)`` receives after every fitness call."""

    iteration: int
    evaluations: int
    gbest: float
    best_fitness_iter: float
    mean_fitness: float
    w: float
    c1: float
    c2: float
    diversity: float


@dataclass
class PSOResult:
    """Plain record of one run. Arrays indexed by iteration k = 0..K-1 (see module docstring)."""

    variant: str
    best_position: np.ndarray  # (D,)
    best_fitness: float
    evaluations: int
    gbest: np.ndarray  # (K,) best cost found up to and including iteration k
    mean_fitness: np.ndarray  # (K,) mean of the finite fitness values of iteration k
    best_fitness_iter: np.ndarray  # (K,) the swarm's best at iteration k
    w: np.ndarray  # (K,)
    c1: np.ndarray
    c2: np.ndarray
    mean_abs_velocity: np.ndarray  # (K,) eq (22) V-bar of the velocity that produced iteration k
    diversity: np.ndarray  # (K,) mean |x_i - centroid| / |high - low| (bounds' diagonal)
    positions: np.ndarray  # (K, N, D) evaluated points
    fitness: np.ndarray  # (K, N) values as returned (NaN kept; treated as +inf internally)
    fitness_time: float  # seconds inside the fitness function
    optimiser_time: float  # seconds in the optimiser's own code (excludes fitness and callback)
    nan_count: int  # number of non-finite fitness values seen


# --------------------------------------------------------------------------- operators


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


def velocity_limit(bounds: np.ndarray, cfg: PSOConfig) -> np.ndarray:
    """Per-dimension clamp v_max_j = v_max_fraction * (high_j - low_j); eq (23) averages it."""
    return cfg.v_max_fraction * (bounds[:, 1] - bounds[:, 0])


def init_swarm(bounds: np.ndarray, cfg: PSOConfig, rng: np.random.Generator) -> Swarm:
    """Uniform positions in the box, uniform velocities in [-v_max, v_max]; bests not yet known."""
    low, high = bounds[:, 0], bounds[:, 1]
    n, d = cfg.particles, bounds.shape[0]
    v_max = velocity_limit(bounds, cfg)
    position = np.clip(rng.uniform(low, high, size=(n, d)), low, high)  # clip: round-off only
    velocity = rng.uniform(-v_max, v_max, size=(n, d))
    return Swarm(position, velocity, position.copy(), np.full(n, np.inf), position[0].copy(), np.inf, bounds)


def sapso_ratio(swarm: Swarm, cfg: PSOConfig) -> float:
    """1 - exp(-V-bar / V_max) with V-bar (eq 22) = mean |v_ij| and V_max (eq 23) = mean_j v_max_j."""
    v_bar = float(np.mean(np.abs(swarm.velocity)))
    v_max = float(np.mean(velocity_limit(swarm.bounds, cfg)))
    return 1.0 - math.exp(-v_bar / v_max)


def coefficients(variant: str, k: int, swarm: Swarm, cfg: PSOConfig) -> tuple[float, float, float]:
    """(w, c1, c2) of step k = 0..K-2 (the step from iteration k to k+1)."""
    if variant == "classic":
        return cfg.w, cfg.c1, cfg.c2
    if variant == "tviw":
        steps = cfg.iterations - 1  # the paper's N: the schedule spans exactly the steps taken
        phase = math.cos(math.pi * k / (2 * max(steps - 1, 1)))  # 1 at the first step, 0 at the last
        span = cfg.w_max - cfg.w_min
        w = cfg.w_min + span * phase if cfg.tviw_schedule == "decreasing" else cfg.w_max - span * phase
        return w, cfg.c1, cfg.c2
    if variant == "sapso":
        s = sapso_ratio(swarm, cfg)
        c1 = cfg.alpha * s
        return cfg.w_min + (cfg.w_max - cfg.w_min) * s, c1, cfg.alpha - c1
    raise ValueError(f"variant must be one of {VARIANTS[:3]} for a PSO step, got {variant!r}")


def update_velocity(swarm: Swarm, w: float, c1: float, c2: float, v_max: np.ndarray,
                    rng: np.random.Generator) -> np.ndarray:
    """Eq (20), r1 and r2 drawn per particle and dimension, then clamped to [-v_max, v_max]."""
    x = swarm.position
    r1 = rng.random(x.shape)
    r2 = rng.random(x.shape)
    v = w * swarm.velocity + c1 * r1 * (swarm.pbest_pos - x) + c2 * r2 * (swarm.gbest_pos - x)
    return np.clip(v, -v_max, v_max)


def update_position(position: np.ndarray, velocity: np.ndarray, bounds: np.ndarray, boundary: str,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Eq (21) in its standard form X(k+1) = X(k) + V(k+1), then boundary handling.

    clip: clip the coordinate and zero that velocity component; reflect: mirror the coordinate
    into the box and negate that velocity component (one mirror suffices since |v| <= high-low);
    random: redraw the coordinate uniformly in the box, keep the velocity.
    """
    low, high = bounds[:, 0], bounds[:, 1]
    x = position + velocity
    v = velocity.copy()
    out = (x < low) | (x > high)
    if not out.any():
        return x, v
    if boundary == "clip":
        x = np.clip(x, low, high)
        v[out] = 0.0
    elif boundary == "reflect":
        x = np.where(x < low, 2 * low - x, x)
        x = np.where(x > high, 2 * high - x, x)
        x = np.clip(x, low, high)  # guards round-off only
        v[out] = -v[out]
    else:
        x = np.clip(np.where(out, rng.uniform(low, high, size=x.shape), x), low, high)
    return x, v


def update_bests(swarm: Swarm, position: np.ndarray, velocity: np.ndarray, cost: np.ndarray) -> Swarm:
    """Move the swarm to (position, velocity) with sanitised ``cost``; strict-improvement bests."""
    better = cost < swarm.pbest_cost
    pbest_pos = np.where(better[:, None], position, swarm.pbest_pos)
    pbest_cost = np.where(better, cost, swarm.pbest_cost)
    i = int(np.argmin(pbest_cost))
    gbest_pos, gbest_cost = swarm.gbest_pos, swarm.gbest_cost
    if pbest_cost[i] < gbest_cost:
        gbest_pos, gbest_cost = pbest_pos[i].copy(), float(pbest_cost[i])
    return replace(swarm, position=position, velocity=velocity, pbest_pos=pbest_pos,
                   pbest_cost=pbest_cost, gbest_pos=gbest_pos, gbest_cost=gbest_cost)


def poli_stable(w: float, c1: float, c2: float) -> bool:
    """Poli's order-2 stability region: |w| < 1 and c1 + c2 < 24 (1 - w^2) / (7 - 5 w)."""
    return abs(w) < 1 and c1 + c2 < 24 * (1 - w * w) / (7 - 5 * w)


# --------------------------------------------------------------------------- driver helpers


class _Evaluator:
    """Calls the fitness once per swarm, checks the shape, applies nan_policy, keeps time and counts."""

    def __init__(self, fitness: Fitness, cfg: PSOConfig):
        self.fitness, self.cfg = fitness, cfg
        self.calls = self.evaluations = self.nan_count = 0
        self.seconds = 0.0

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t0 = time.perf_counter()
        raw = self.fitness(x.copy())
        self.seconds += time.perf_counter() - t0
        raw = np.asarray(raw, dtype=float)
        if raw.shape != (x.shape[0],):
            raise ValueError(f"fitness must return shape ({x.shape[0]},) for a swarm of shape "
                             f"{x.shape}, got {raw.shape}")
        bad = ~np.isfinite(raw)
        if bad.any() and self.cfg.nan_policy == "raise":
            raise ValueError(f"fitness returned {int(bad.sum())} non-finite value(s) (nan_policy='raise')")
        self.calls += 1
        self.evaluations += raw.size
        self.nan_count += int(bad.sum())
        return raw, np.where(bad, np.inf, raw)


class _Trace:
    """Per-iteration history shared by the PSO and DE drivers."""

    def __init__(self, k: int, n: int, bounds: np.ndarray, callback):
        d = bounds.shape[0]
        self.bounds, self.callback, self.callback_seconds = bounds, callback, 0.0
        self.diag = float(np.linalg.norm(bounds[:, 1] - bounds[:, 0]))
        self.cols = {name: np.full(k, np.nan) for name in
                     ("gbest", "mean_fitness", "best_fitness_iter", "w", "c1", "c2",
                      "mean_abs_velocity", "diversity")}
        self.positions = np.full((k, n, d), np.nan)
        self.fitness = np.full((k, n), np.nan)

    def record(self, k, x, raw, cost, gbest, evaluations, coeffs=(np.nan,) * 3, velocity=None):
        c = self.cols
        finite = raw[np.isfinite(raw)]
        c["gbest"][k] = gbest
        c["mean_fitness"][k] = finite.mean() if finite.size else np.nan
        c["best_fitness_iter"][k] = cost.min()
        c["w"][k], c["c1"][k], c["c2"][k] = coeffs
        if velocity is not None:
            c["mean_abs_velocity"][k] = np.mean(np.abs(velocity))
        c["diversity"][k] = np.mean(np.linalg.norm(x - x.mean(axis=0), axis=1)) / self.diag
        self.positions[k], self.fitness[k] = x, raw
        if self.callback is not None:
            t0 = time.perf_counter()
            self.callback(k, IterationRecord(k, evaluations, float(gbest), float(cost.min()),
                                             float(c["mean_fitness"][k]), *map(float, coeffs),
                                             float(c["diversity"][k])))
            self.callback_seconds += time.perf_counter() - t0

    def result(self, variant, best_position, best_fitness, ev: _Evaluator, wall: float) -> PSOResult:
        return PSOResult(variant=variant, best_position=np.asarray(best_position, dtype=float),
                         best_fitness=float(best_fitness), evaluations=ev.evaluations, **self.cols,
                         positions=self.positions, fitness=self.fitness, fitness_time=ev.seconds,
                         optimiser_time=max(wall - ev.seconds - self.callback_seconds, 0.0),
                         nan_count=ev.nan_count)


def optimise(fitness: Fitness, bounds, config: PSOConfig, rng: np.random.Generator,
             callback: Callable[[int, IterationRecord], object] | None = None) -> PSOResult:
    """Minimise ``fitness`` ((N, D) -> (N,)) over ``bounds`` ((D, 2)); one fitness call per iteration.

    Budget: ``config.particles * config.iterations`` evaluations in ``config.iterations`` calls
    (iteration 0 = the initial swarm). ``variant="de"`` runs the scipy DE baseline (de.py).
    """
    if not isinstance(config, PSOConfig):
        raise TypeError(f"config must be a PSOConfig, got {type(config).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    bounds = check_bounds(bounds)
    if config.variant == "de":
        from .de import optimise_de

        return optimise_de(fitness, bounds, config, rng, callback)

    t_start = time.perf_counter()
    ev = _Evaluator(fitness, config)
    trace = _Trace(config.iterations, config.particles, bounds, callback)
    v_max = velocity_limit(bounds, config)
    swarm = init_swarm(bounds, config, rng)
    raw, cost = ev(swarm.position)
    swarm = update_bests(swarm, swarm.position, swarm.velocity, cost)
    trace.record(0, swarm.position, raw, cost, swarm.gbest_cost, ev.evaluations, velocity=swarm.velocity)
    for k in range(1, config.iterations):
        coeffs = coefficients(config.variant, k - 1, swarm, config)
        velocity = update_velocity(swarm, *coeffs, v_max, rng)
        position, velocity = update_position(swarm.position, velocity, bounds, config.boundary, rng)
        raw, cost = ev(position)
        swarm = update_bests(swarm, position, velocity, cost)
        trace.record(k, position, raw, cost, swarm.gbest_cost, ev.evaluations, coeffs, velocity)
    return trace.result(config.variant, swarm.gbest_pos, swarm.gbest_cost, ev,
                        time.perf_counter() - t_start)
