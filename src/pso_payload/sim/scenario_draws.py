"""Scenario draws (conf group ``scenario``): training draws, held-out draws, initial-state noise.

A scenario is drawn from (layout family, scenario seed). The seed, through one
``numpy.random.SeedSequence``, drives three independent streams: the obstacle field (the family's
generator, layouts.random_layout: positions, sizes, and the moving obstacles' speeds and headings
redrawn as in §IV: uniform in [0.001, 0.5] m/s, uniform heading), the gusts (its
``disturbance_seed``, used when ``sim.disturbance=gusts``) and the initial-state noise:

* position: the payload starts offset by (N(0, s_p^2), N(0, s_p^2), 0) from the layout's start [m];
* attitude: roll and pitch N(0, s_a^2) [rad] (yaw 0);
* cable swing: every link tilted from the vertical by |N(0, s_s^2)| [rad] towards a uniform azimuth
  from the quadrotor's hover point above the (offset) start, lifted by SWING_LIFT so that the
  swinging payload clears the ground (a payload resting on the ground cannot swing), all at rest.

``distribution = fixed`` keeps the named layout's own field (its fixed ``layout.seed``) and draws
only the noise; ``family`` draws the field too. Splits: held-out seeds are HELD_OUT_BASE + m
(m = 0, 1, ..., fixed for everyone); training seeds are drawn from [0, HELD_OUT_BASE) by a
generator seeded with the job seed, so the two never overlap.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .layouts import PAPER_START, PAPER_TARGET, layout_params, make_layout, random_layout
from .plant import hanging_state, slices
from .scenario import Scenario

HELD_OUT_BASE = 1_000_000_000
TRAINING_STREAM = 20_251_213  # mixes the job seed into its own stream (not the optimiser's)
DISTRIBUTIONS = ("fixed", "family")
AGGREGATES = ("mean", "cvar", "worst")
START_MARGIN = 1.0  # a drawn (noisy) start or the target must be this far from every obstacle [m]
SWING_LIFT = 0.2  # with swing noise the vehicle starts this much higher [m]


class ScenarioError(ValueError):
    """A scenario cannot be drawn; the message names the family, the seed and the reason."""


@dataclass(frozen=True)
class ScenarioConfig:
    """How the training scenarios of a job (and the held-out ones of the evaluation) are drawn."""

    distribution: str = "fixed"  # fixed: the named layout's field; family: fields drawn from its family
    train: int = 1  # K training scenarios per evaluation (every particle flies the same K)
    aggregate: str = "mean"  # objective over the K: mean | cvar | worst (sim/fitness.py)
    alpha: float = 0.8  # CVaR level: the mean of the ceil((1 - alpha) K) worst
    position_noise: float = 0.0  # s_p [m]
    attitude_noise: float = 0.0  # s_a [rad]
    swing_noise: float = 0.0  # s_s [rad]
    held_out: int = 100  # M held-out scenarios of the evaluation stage

    def __post_init__(self) -> None:
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"scenario.distribution must be one of {DISTRIBUTIONS}, got {self.distribution!r}")
        if self.aggregate not in AGGREGATES:
            raise ValueError(f"scenario.aggregate must be one of {AGGREGATES}, got {self.aggregate!r}")
        for name, lo in (("train", 1), ("held_out", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= 10_000:
                raise ValueError(f"scenario.{name} must be an integer in [{lo}, 10000], got {v!r}")
        if isinstance(self.alpha, bool) or not isinstance(self.alpha, (int, float)) or not 0 <= self.alpha < 1:
            raise ValueError(f"scenario.alpha must be in [0, 1), got {self.alpha!r}")
        for name, hi in (("position_noise", 10.0), ("attitude_noise", 0.5), ("swing_noise", 1.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 <= v <= hi):
                raise ValueError(f"scenario.{name} must be in [0, {hi}], got {v!r}")
        if self.distribution == "fixed" and self.train > 1 and not self.noisy:
            raise ValueError("scenario.train > 1 with scenario.distribution=fixed and no noise would fly the same "
                             "scenario K times; use distribution=family or set a noise")

    @property
    def noisy(self) -> bool:
        return self.position_noise > 0 or self.attitude_noise > 0 or self.swing_noise > 0


def training_seeds(job_seed: int, k: int) -> np.ndarray:
    """K distinct training scenario seeds in [0, HELD_OUT_BASE) from the job seed."""
    rng = np.random.default_rng([int(job_seed), TRAINING_STREAM])
    return np.sort(rng.choice(HELD_OUT_BASE, size=k, replace=False)).astype(np.int64)


def held_out_seeds(m: int) -> np.ndarray:
    """The M fixed held-out scenario seeds HELD_OUT_BASE + 0 .. M - 1."""
    return HELD_OUT_BASE + np.arange(m, dtype=np.int64)


def initial_state(vehicle, start, rng: np.random.Generator, cfg: ScenarioConfig):
    """(plant state, payload start) with the stated noise; at rest, payload at the (offset) start."""
    n = vehicle.n
    start = np.asarray(start, dtype=np.float64).copy()
    start[:2] += rng.normal(0.0, cfg.position_noise, 2) if cfg.position_noise > 0 else 0.0
    tilt = np.abs(rng.normal(0.0, cfg.swing_noise, n)) if cfg.swing_noise > 0 else np.zeros(n)
    azimuth = rng.uniform(0.0, 2 * math.pi, n)
    q = np.column_stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), np.cos(tilt)])
    quad = start - np.array([0.0, 0.0, vehicle.cable_length])
    if cfg.swing_noise > 0:
        quad[2] -= SWING_LIFT
    start = quad + np.sum(np.asarray(vehicle.link_lengths)[:, None] * q, axis=0)  # where the payload is
    s = hanging_state(vehicle, quad)
    sl = slices(n)
    s[sl["q"]] = q.ravel()
    roll, pitch = rng.normal(0.0, cfg.attitude_noise, 2) if cfg.attitude_noise > 0 else (0.0, 0.0)
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    R = np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])  # Ry(pitch) Rx(roll)
    s[sl["R"]] = R.ravel()
    return s, start


def draw(family: str, seed: int, cfg: ScenarioConfig, vehicle, layout_seed: int | None = None,
         overrides: dict | None = None) -> Scenario:
    """The scenario of ``family`` (a named layout) and scenario ``seed`` (see the module docstring)."""
    overrides = dict(overrides or {})
    ss = np.random.SeedSequence([int(seed)])
    field_ss, gust_ss, noise_ss = ss.spawn(3)
    start = overrides.pop("start", PAPER_START)
    target = overrides.pop("target", PAPER_TARGET)
    try:
        if cfg.distribution == "fixed":
            base = make_layout(family, seed=layout_seed, start=start, target=target, **overrides)
        else:
            params = dataclasses.replace(layout_params(family), **overrides)
            base = random_layout(params, np.random.default_rng(field_ss), start, target, name=family,
                                 seed=int(seed))
    except (RuntimeError, ValueError) as exc:
        raise ScenarioError(f"scenario family {family!r}, seed {int(seed)}: cannot draw it ({exc})") from None
    noise = np.random.default_rng(noise_ss)
    if cfg.noisy:
        init, pstart = initial_state(vehicle, base.start, noise, cfg)
    else:
        init, pstart = None, base.start
    gust_seed = int(gust_ss.generate_state(1)[0])
    try:
        return Scenario(name=f"{family}#{int(seed)}", start=pstart, target=base.target, obstacles=base.obstacles,
                        region=base.region, seed=int(seed), margin=min(base.margin, START_MARGIN),
                        cable_length=vehicle.cable_length, initial_state=init, disturbance_seed=gust_seed)
    except ValueError as exc:
        raise ScenarioError(f"scenario family {family!r}, seed {int(seed)}: {exc}") from None


def training(family: str, job_seed: int, cfg: ScenarioConfig, vehicle, layout_seed=None, overrides=None) -> list:
    """The job's K training scenarios. K = 1 with distribution=fixed and no noise: the named layout itself."""
    if cfg.train == 1 and cfg.distribution == "fixed" and not cfg.noisy:
        o = dict(overrides or {})
        return [make_layout(family, seed=layout_seed, **o)]
    return [draw(family, s, cfg, vehicle, layout_seed, overrides) for s in training_seeds(job_seed, cfg.train)]


def held_out(family: str, cfg: ScenarioConfig, vehicle, m: int | None = None, layout_seed=None,
             overrides=None) -> list:
    """The M held-out scenarios of ``family`` (the same for every job and variant)."""
    return [draw(family, s, cfg, vehicle, layout_seed, overrides) for s in held_out_seeds(m or cfg.held_out)]
