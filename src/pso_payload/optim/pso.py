"""Particle swarm optimisers of §III.A.2 (eqs 20-23): classic PSO, PSO-TVIW and SAPSO.

Style follows the PySwarms backend: a plain ``Swarm`` record and one pure function per operator;
all randomness comes from the ``numpy.random.Generator`` passed in. Choices the paper leaves
open are recorded in docs/model.md (section 7). Interface and conventions: base.py.

Iteration 0 evaluates the initial swarm; every later iteration applies one velocity/position
step (eqs 20-21) and evaluates the moved swarm, so a Budget of K iterations means K fitness
calls and K-1 steps. Row k of ``w, c1, c2`` holds the coefficients of the step that produced
iteration k (row 0 is NaN: no step produced the initial swarm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import Ask, Budget, Callback, Fitness, OptimResult, check_choice, check_real, minimise

PSO_VARIANTS = ("classic", "tviw", "sapso")
TVIW_SCHEDULES = ("decreasing", "printed")
BOUNDARIES = ("clip", "reflect", "random")


@dataclass(frozen=True)
class PSOConfig:
    """PSO settings; defaults are the paper's §IV values (the budget is a base.Budget: 50 x 100)."""

    variant: str = "classic"
    w: float = 0.6  # classic inertia weight (§IV)
    w_min: float = 0.5  # TVIW / SAPSO range (§IV: w in [0.5, 0.9])
    w_max: float = 0.9
    c1: float = 2.0  # classic and TVIW acceleration coefficients (§IV: c1 = c2 = 2)
    c2: float = 2.0
    alpha: float = 4.0  # SAPSO c1 + c2 = alpha; 4 keeps the classic sum
    tviw_schedule: str = "decreasing"  # "printed" = eq as printed, w rises w_min -> w_max
    v_max_fraction: float = 0.2  # v_max_j = fraction * (high_j - low_j)
    boundary: str = "clip"  # clip (+ zero that velocity), reflect, random

    def __post_init__(self):
        check_choice("variant", self.variant, PSO_VARIANTS)
        check_real("w_min", self.w_min, 0.0, 1.2)
        check_real("w_max", self.w_max, 0.0, 1.2)
        if not self.w_min < self.w_max:
            raise ValueError(f"w_min must be < w_max (0 <= w_min < w_max <= 1.2), got {self.w_min}, {self.w_max}")
        check_real("w", self.w, 0.0, 1.2)
        check_real("c1", self.c1, 0.0, math.inf)
        check_real("c2", self.c2, 0.0, math.inf)
        check_real("alpha", self.alpha, 0.0, math.inf, low_open=True)
        check_real("v_max_fraction", self.v_max_fraction, 0.0, 1.0, low_open=True)
        check_choice("tviw_schedule", self.tviw_schedule, TVIW_SCHEDULES)
        check_choice("boundary", self.boundary, BOUNDARIES)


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


# --------------------------------------------------------------------------- operators


def velocity_limit(bounds: np.ndarray, cfg: PSOConfig) -> np.ndarray:
    """Per-dimension clamp v_max_j = v_max_fraction * (high_j - low_j); eq (23) averages it."""
    return cfg.v_max_fraction * (bounds[:, 1] - bounds[:, 0])


def init_swarm(bounds: np.ndarray, cfg: PSOConfig, n: int, rng: np.random.Generator) -> Swarm:
    """n particles: uniform positions in the box, uniform velocities in [-v_max, v_max]; bests not yet known."""
    low, high = bounds[:, 0], bounds[:, 1]
    d = bounds.shape[0]
    v_max = velocity_limit(bounds, cfg)
    position = np.clip(rng.uniform(low, high, size=(n, d)), low, high)  # clip: round-off only
    velocity = rng.uniform(-v_max, v_max, size=(n, d))
    return Swarm(position, velocity, position.copy(), np.full(n, np.inf), position[0].copy(), np.inf, bounds)


def sapso_ratio(swarm: Swarm, cfg: PSOConfig) -> float:
    """1 - exp(-V-bar / V_max) with V-bar (eq 22) = mean |v_ij| and V_max (eq 23) = mean_j v_max_j."""
    v_bar = float(np.mean(np.abs(swarm.velocity)))
    v_max = float(np.mean(velocity_limit(swarm.bounds, cfg)))
    return 1.0 - math.exp(-v_bar / v_max)


def coefficients(variant: str, k: int, swarm: Swarm, cfg: PSOConfig, iterations: int) -> tuple[float, float, float]:
    """(w, c1, c2) of step k = 0..K-2 (the step from iteration k to k+1) of a run of K = ``iterations``."""
    if variant == "classic":
        return cfg.w, cfg.c1, cfg.c2
    if variant == "tviw":
        steps = iterations - 1  # the paper's N: the schedule spans exactly the steps taken
        phase = math.cos(math.pi * k / (2 * max(steps - 1, 1)))  # 1 at the first step, 0 at the last
        span = cfg.w_max - cfg.w_min
        w = cfg.w_min + span * phase if cfg.tviw_schedule == "decreasing" else cfg.w_max - span * phase
        return w, cfg.c1, cfg.c2
    if variant == "sapso":
        s = sapso_ratio(swarm, cfg)
        c1 = cfg.alpha * s
        return cfg.w_min + (cfg.w_max - cfg.w_min) * s, c1, cfg.alpha - c1
    raise ValueError(f"variant must be one of {PSO_VARIANTS} for a PSO step, got {variant!r}")


def update_velocity(swarm: Swarm, w: float, c1: float, c2: float, v_max: np.ndarray,
                    rng: np.random.Generator) -> np.ndarray:
    """Eq (20), r1 and r2 drawn per particle and dimension, then clamped to [-v_max, v_max]."""
    x = swarm.position
    r1 = rng.random(x.shape)
    r2 = rng.random(x.shape)
    v = w * swarm.velocity + c1 * r1 * (swarm.pbest_pos - x) + c2 * r2 * (swarm.gbest_pos - x)
    return np.minimum(np.maximum(v, -v_max, out=v), v_max, out=v)  # = np.clip, without its wrapper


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
    return Swarm(position, velocity, pbest_pos, pbest_cost, gbest_pos, gbest_cost, swarm.bounds)


def poli_stable(w: float, c1: float, c2: float) -> bool:
    """Poli's order-2 stability region: |w| < 1 and c1 + c2 < 24 (1 - w^2) / (7 - 5 w)."""
    return abs(w) < 1 and c1 + c2 < 24 * (1 - w * w) / (7 - 5 * w)


# --------------------------------------------------------------------------- ask/tell


class SwarmSearch:
    """The swarm as an ask/tell optimiser (base.minimise): ask 0 is the initial swarm, every later ask
    one velocity/position step (eqs 20-21); tell moves the swarm there and updates the bests."""

    info = None

    def __init__(self, config: PSOConfig, bounds: np.ndarray, budget: Budget, rng: np.random.Generator):
        self.config, self.bounds, self.iterations, self.rng = config, bounds, budget.iterations, rng
        self.v_max = velocity_limit(bounds, config)
        self.swarm = init_swarm(bounds, config, budget.particles, rng)
        self.k = 0  # batches told
        self.moved = (self.swarm.position, self.swarm.velocity)

    def stop(self) -> bool:
        return False

    def ask(self) -> Ask:
        sw, cfg = self.swarm, self.config
        if self.k == 0:
            return Ask(sw.position, velocity=sw.velocity)
        coeffs = coefficients(cfg.variant, self.k - 1, sw, cfg, self.iterations)
        velocity = update_velocity(sw, *coeffs, self.v_max, self.rng)
        position, velocity = update_position(sw.position, velocity, self.bounds, cfg.boundary, self.rng)
        self.moved = (position, velocity)
        # a particle's exact value matters only if it can beat its personal best (strict <, update_bests)
        return Ask(position, sw.pbest_cost, coeffs, velocity)

    def tell(self, cost: np.ndarray, exact: np.ndarray) -> None:
        self.swarm = update_bests(self.swarm, *self.moved, cost)
        self.k += 1


def run(config: PSOConfig, fitness: Fitness, bounds: np.ndarray, budget: Budget, rng: np.random.Generator,
        callback: Callback | None = None) -> OptimResult:
    """Minimise ``fitness`` over ``bounds`` (D, 2) with ``budget.particles`` particles for ``budget.iterations``
    iterations (one fitness call each)."""
    return minimise(config.variant, SwarmSearch(config, bounds, budget, rng), fitness, bounds, budget, callback)
