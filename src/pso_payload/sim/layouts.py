"""Obstacle layouts: the random generator and the named, seeded layouts, each a Scenario (scenario.py).

The paper (§IV) disperses static obstacles randomly between start and target and gives moving
ones a random speed in [0.001, 0.5] m/s; obstacles are "huge" in height so the vehicle goes
around them, not over. The payload starts on the ground at ``start`` with the quadrotor 0.75 m
(3 x 0.25 m links) above it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .obstacles import BOX, CYLINDER, Obstacles, distances, segment_distance
from .scenario import Scenario, check_point, check_region, key_points

PAPER_START = (0.0, 0.0, 0.0)
PAPER_TARGET = (45.0, 60.0, -10.0)


@dataclass(frozen=True)
class LayoutParams:
    """Random layout parameters. Lengths in m, speeds in m/s, times in s.

    The first ``n_blockers`` static obstacles are centred (with a small jitter) on the x-y line
    from start to target so the straight path is obstructed; the rest are drawn uniformly in
    ``region``. ``min_separation`` is the x-y surface gap between any two obstacles at t = 0,
    ``clearance`` the 3-D gap to the start/target key points; moving obstacles also keep
    ``clearance`` from the target over t in [0, moving_horizon].
    """

    n_static: int = 14
    n_moving: int = 6
    n_blockers: int = 0
    box_fraction: float = 0.5
    box_half: tuple = (1.0, 3.0)
    radius: tuple = (1.0, 2.5)
    z: tuple = (-30.0, 0.0)
    region: tuple = ((5.0, 42.0), (5.0, 56.0))
    speed: tuple = (0.001, 0.5)
    min_separation: float = 4.0
    clearance: float = 4.0
    moving_horizon: float = 120.0
    max_tries: int = 2000

    def __post_init__(self) -> None:
        for name in ("n_static", "n_moving", "n_blockers", "max_tries"):
            v = getattr(self, name)
            lo = 1 if name == "max_tries" else 0
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo:
                raise ValueError(f"LayoutParams.{name} must be an integer >= {lo}, got {v!r}")
        if self.n_blockers > self.n_static:
            raise ValueError(f"LayoutParams.n_blockers must be in [0, n_static = {self.n_static}], got {self.n_blockers}")
        if not 0.0 <= self.box_fraction <= 1.0:
            raise ValueError(f"LayoutParams.box_fraction must be in [0, 1], got {self.box_fraction}")
        for name, strict in (("box_half", True), ("radius", True), ("speed", False)):
            r = np.asarray(getattr(self, name), dtype=np.float64)
            ok = r.shape == (2,) and np.all(np.isfinite(r)) and r[0] <= r[1] and (r[0] > 0 if strict else r[0] >= 0)
            if not ok:
                allowed = "0 < lo <= hi" if strict else "0 <= lo <= hi"
                raise ValueError(f"LayoutParams.{name} must be a finite range (lo, hi) with {allowed}, got {getattr(self, name)}")
        if len(self.z) != 2 or not (np.all(np.isfinite(self.z)) and self.z[0] < self.z[1]):
            raise ValueError(f"LayoutParams.z must be (z_lo, z_hi) finite with z_lo < z_hi (z down), got {self.z}")
        check_region(self.region, "LayoutParams")
        for name in ("min_separation", "clearance", "moving_horizon"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"LayoutParams.{name} must be a finite value >= 0, got {v}")


def xy_gap(a, b) -> float:
    """Exact x-y surface gap [m] between two obstacle records (OBSTACLE_DTYPE) at t = 0 (<= 0 if overlapping)."""
    d = np.abs(np.array([a["cx"] - b["cx"], a["cy"] - b["cy"]]))
    if a["kind"] == CYLINDER and b["kind"] == CYLINDER:
        return float(np.hypot(*d) - a["r"] - b["r"])
    if a["kind"] == BOX and b["kind"] == BOX:
        q = d - np.array([a["hx"], a["hy"]]) - np.array([b["hx"], b["hy"]])
        r = 0.0
    else:  # box vs disc: box distance to the disc centre minus the radius
        bx, cy = (a, b) if a["kind"] == BOX else (b, a)
        q = d - np.array([bx["hx"], bx["hy"]])
        r = cy["r"]
    return float(np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0) - r)


def _draw(params: LayoutParams, rng: np.random.Generator, i: int, start, target) -> Obstacles:
    """Draw candidate obstacle i (blockers first, then static, then moving)."""
    is_box = rng.random() < params.box_fraction
    half = rng.uniform(*params.box_half, size=2) if is_box else np.zeros(2)
    radius = 0.0 if is_box else rng.uniform(*params.radius)
    if i < params.n_blockers:
        line = (target - start)[:2]
        frac = (i + 1 + rng.uniform(-0.25, 0.25)) / (params.n_blockers + 1)
        normal = np.array([-line[1], line[0]]) / max(np.linalg.norm(line), 1e-12)
        inner = half.min() if is_box else radius  # offset < inner size keeps the line inside
        center = start[:2] + frac * line + rng.uniform(-0.3, 0.3) * inner * normal
    else:
        (x0, x1), (y0, y1) = params.region
        center = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
    velocity = np.zeros(2)
    if i >= params.n_static:
        heading = rng.uniform(0.0, 2 * np.pi)
        velocity = rng.uniform(*params.speed) * np.array([np.cos(heading), np.sin(heading)])
    if is_box:
        return Obstacles.box(center, half, params.z, velocity)
    return Obstacles.cylinder(center, radius, params.z, velocity)


def _acceptable(cand: Obstacles, placed: list, params: LayoutParams, keys: dict, targets: tuple) -> bool:
    row = cand.packed()[0]
    if any(xy_gap(row, p) < params.min_separation for p in placed):
        return False
    if np.any(distances(cand, 0.0, np.array(list(keys.values()))) <= params.clearance):
        return False
    if cand.moving[0] and params.moving_horizon > 0:  # relative to the obstacle the point moves by -v t
        pk, v = cand.packed(), np.r_[cand.velocity[0], 0.0] * params.moving_horizon
        for label in targets:
            p = keys[label]
            if segment_distance(pk, 0, 0.0, *p, *(p - v)) <= params.clearance:
                return False
    return True


def random_layout(params: LayoutParams, rng: np.random.Generator, start=PAPER_START, target=PAPER_TARGET,
                  name: str = "random", seed: int | None = None) -> Scenario:
    """Rejection-sample a Scenario: ``params.max_tries`` attempts per obstacle, else RuntimeError."""
    start = check_point(start, "start")
    target = check_point(target, "target")
    keys = key_points(start, target, 0.75)
    placed: list[np.ndarray] = []
    parts: list[Obstacles] = []
    total = params.n_static + params.n_moving
    for i in range(total):
        for _ in range(params.max_tries):
            cand = _draw(params, rng, i, start, target)
            if _acceptable(cand, placed, params, keys, ("payload target", "quadrotor target")):
                placed.append(cand.packed()[0])
                parts.append(cand)
                break
        else:
            what = "blocker" if i < params.n_blockers else "static" if i < params.n_static else "moving"
            raise RuntimeError(
                f"random_layout({name!r}): could not place obstacle {i} of {total} ({what}) in max_tries = "
                f"{params.max_tries} tries; reduce counts, sizes, min_separation or clearance, or enlarge region")
    return Scenario(name, start, target, Obstacles.concat(*parts), params.region, seed, params.clearance)


_NAMED = {  # name -> (LayoutParams, default seed)
    "paper": (LayoutParams(n_static=14, n_moving=6, n_blockers=3), 2024),
    "sparse": (LayoutParams(n_static=5, n_moving=2, n_blockers=1), 11),
    "dense": (LayoutParams(n_static=28, n_moving=6, n_blockers=3, box_half=(1.0, 2.5), radius=(1.0, 2.0),
                           region=((2.0, 46.0), (2.0, 62.0)), max_tries=5000), 7),
    "static": (LayoutParams(n_static=15, n_moving=0, n_blockers=3), 3),
}
LAYOUTS = tuple(_NAMED)


def _check_name(name: str) -> None:
    if name not in _NAMED:
        raise ValueError(f"unknown layout {name!r}; valid layouts: {', '.join(LAYOUTS)}")


def layout_params(name: str) -> LayoutParams:
    """LayoutParams of a named layout."""
    _check_name(name)
    return _NAMED[name][0]


def make_layout(name: str, seed: int | None = None, **overrides) -> Scenario:
    """Named layout (paper start/target), deterministic per seed (None -> the layout's fixed seed).

    ``overrides`` replace LayoutParams fields; ``start`` and ``target`` may be overridden too.
    """
    _check_name(name)
    params, default_seed = _NAMED[name]
    start = overrides.pop("start", PAPER_START)
    target = overrides.pop("target", PAPER_TARGET)
    fields = {f.name for f in dataclasses.fields(LayoutParams)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise ValueError(f"make_layout: unknown override(s) {unknown}; valid: start, target, {', '.join(sorted(fields))}")
    params = dataclasses.replace(params, **overrides)
    seed = default_seed if seed is None else seed
    return random_layout(params, np.random.default_rng(seed), start, target, name=name, seed=seed)
