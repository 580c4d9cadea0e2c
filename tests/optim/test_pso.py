"""Tests of the optimisers (optim/pso.py, de.py, base.py, registry.py); choices are in docs/model.md (section 7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pso_payload.optim.base import Budget
from pso_payload.optim.pso import (
    BOUNDARIES,
    PSOConfig,
    Swarm,
    coefficients,
    init_swarm,
    poli_stable,
    update_position,
    update_velocity,
    velocity_limit,
)
from pso_payload.optim.registry import make_config, optimise

VARIANTS = ("classic", "tviw", "sapso", "de")  # the paper's three and the DE baseline (tests/optim/ has the rest)

PSO_VARIANTS = ("classic", "tviw", "sapso")


# --------------------------------------------------------------------------- benchmark functions


def sphere(x):
    return np.sum(x**2, axis=1)


def rosenbrock(x):
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def rastrigin(x):
    return 10.0 * x.shape[1] + np.sum(x**2 - 10.0 * np.cos(2 * np.pi * x), axis=1)


def griewank(x):
    i = np.arange(1, x.shape[1] + 1)
    return 1.0 + np.sum(x**2, axis=1) / 4000.0 - np.prod(np.cos(x / np.sqrt(i)), axis=1)


FUNCTIONS = {  # name: (function, half-width of the symmetric search box); all have f* = 0
    "sphere": (sphere, 5.12),
    "rosenbrock": (rosenbrock, 5.0),
    "rastrigin": (rastrigin, 5.12),
    "griewank": (griewank, 600.0),
}

SEEDS = range(5)
BUDGET = {6: (50, 1000), 30: (50, 1000)}  # D: (particles, iterations)

# Median best fitness over SEEDS must be <= tol (f* = 0). Medians measured when written
# (numpy 2.4, scipy 1.17) are in the comments; tolerances leave ~2-10x head-room, or one
# Rastrigin local-minimum step (~1) where a variant lands in the nearest local minimum.
TOLERANCES = [
    # fn, D, variant, tol        measured median
    ("sphere", 6, "classic", 1e-6),  # 8e-54
    ("sphere", 6, "tviw", 1e-6),  # 2e-23
    ("sphere", 6, "sapso", 1e-6),  # 2e-12
    ("sphere", 6, "de", 1e-6),  # 0
    ("rosenbrock", 6, "classic", 2.0),  # 0.30  (PSO crawls along the valley)
    ("rosenbrock", 6, "tviw", 2.0),  # 0.81
    ("rosenbrock", 6, "sapso", 2.0),  # 0.57
    ("rosenbrock", 6, "de", 1e-6),  # 2e-29
    ("rastrigin", 6, "classic", 2.0),  # 0.995 (one local minimum away)
    ("rastrigin", 6, "tviw", 1e-3),  # 6e-10
    ("rastrigin", 6, "sapso", 1e-3),  # 3e-8
    ("rastrigin", 6, "de", 2.0),  # 0.995
    ("griewank", 6, "classic", 0.1),  # 0.025
    ("griewank", 6, "tviw", 0.1),  # 0.039
    ("griewank", 6, "sapso", 0.1),  # 0.020
    ("griewank", 6, "de", 0.1),  # 0.030
    ("sphere", 30, "classic", 1e-6),  # 1.5e-8
    ("sphere", 30, "tviw", 1e-2),  # 1.9e-3
    ("sphere", 30, "sapso", 0.3),  # 0.069 (SAPSO keeps oscillating, see docs)
    ("sphere", 30, "de", 1e-6),  # 5e-23
    ("rosenbrock", 30, "classic", 100.0),  # 26
    ("rosenbrock", 30, "tviw", 100.0),  # 28
    ("rosenbrock", 30, "sapso", 200.0),  # 90
    ("rosenbrock", 30, "de", 50.0),  # 10
    ("rastrigin", 30, "classic", 80.0),  # 43
    ("rastrigin", 30, "tviw", 80.0),  # 47
    ("rastrigin", 30, "sapso", 130.0),  # 79
    ("rastrigin", 30, "de", 50.0),  # 22
    ("griewank", 30, "classic", 0.1),  # 0.0099
    ("griewank", 30, "tviw", 1.5),  # 0.67
    ("griewank", 30, "sapso", 2.5),  # 1.23
    ("griewank", 30, "de", 0.05),  # 0
]


@pytest.mark.parametrize("name, dim, variant, tol", TOLERANCES,
                         ids=[f"{n}-{d}D-{v}" for n, d, v, _ in TOLERANCES])
def test_reaches_known_optimum(name, dim, variant, tol):
    fn, half = FUNCTIONS[name]
    particles, iterations = BUDGET[dim]
    best = [optimise(variant, fn, [[-half, half]] * dim, Budget(particles, iterations), np.random.default_rng(s)).best_fitness
            for s in SEEDS]
    assert np.median(best) <= tol, f"median {np.median(best):.3g} > {tol} (all: {best})"


# --------------------------------------------------------------------------- invariants

BOX6 = np.array([[0.001, 1.0]] * 6)  # the paper's gain box


def shifted_sphere(x):
    return np.sum((x - 0.3) ** 2, axis=1)


def run(variant, seed=0, fitness=shifted_sphere, bounds=BOX6, particles=20, iterations=30, nan_policy="worst", **kw):
    return optimise(make_config(variant, **kw), fitness, bounds, Budget(particles, iterations, nan_policy),
                    np.random.default_rng(seed))


@pytest.mark.parametrize("variant", VARIANTS)
def test_same_seed_is_bitwise_identical(variant):
    a, b, c = run(variant, 7), run(variant, 7), run(variant, 8)
    for field in ("best_position", "gbest", "positions", "fitness", "w", "c1", "c2",
                  "mean_abs_velocity", "diversity", "mean_fitness", "best_fitness_iter"):
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=True), field
    assert a.best_fitness == b.best_fitness
    assert not np.array_equal(a.positions, c.positions)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("boundary", BOUNDARIES)
def test_positions_within_bounds_and_steps_within_clamp(variant, boundary):
    # optimum outside the box pushes particles onto the walls
    r = run(variant, fitness=lambda x: np.sum((x - 2.0) ** 2, axis=1), boundary=boundary)
    assert np.all(r.positions >= BOX6[:, 0]) and np.all(r.positions <= BOX6[:, 1])
    if variant != "de" and boundary != "random":  # clip/reflect never move a coordinate further than |v|
        v_max = velocity_limit(BOX6, PSOConfig())
        assert np.all(np.abs(np.diff(r.positions, axis=0)) <= v_max + 1e-12)
        assert np.all(r.mean_abs_velocity <= v_max.mean())


def test_velocity_operator_respects_clamp():
    rng = np.random.default_rng(0)
    cfg = PSOConfig()
    sw = init_swarm(BOX6, cfg, 50, rng)
    sw = Swarm(sw.position, sw.velocity * 50, -sw.position, np.zeros(50), np.full(6, 5.0), 0.0, BOX6)
    v_max = velocity_limit(BOX6, cfg)
    v = update_velocity(sw, 1.2, 50.0, 50.0, v_max, rng)
    assert np.all(np.abs(v) <= v_max) and np.any(np.abs(v) == v_max)


@pytest.mark.parametrize("boundary", BOUNDARIES)
def test_boundary_handling(boundary):
    low, high = BOX6[:, 0], BOX6[:, 1]
    x = np.full((1, 6), 0.9)
    v = np.array([[0.3, -0.1, 0.0, 0.05, 0.2, -0.2]])
    xn, vn = update_position(x, v, BOX6, boundary, np.random.default_rng(0))
    assert np.all((xn >= low) & (xn <= high))
    out = (x + v > high)[0]
    np.testing.assert_allclose(xn[0, ~out], (x + v)[0, ~out])
    if boundary == "clip":
        np.testing.assert_allclose(xn[0, out], high[out])
        assert np.all(vn[0, out] == 0) and np.array_equal(vn[0, ~out], v[0, ~out])
    elif boundary == "reflect":
        np.testing.assert_allclose(xn[0, out], 2 * high[out] - (x + v)[0, out])
        np.testing.assert_allclose(vn[0, out], -v[0, out])
    else:
        assert np.array_equal(vn, v)


@pytest.mark.parametrize("variant", VARIANTS)
def test_gbest_never_worsens_and_matches_history(variant):
    r = run(variant, fitness=rastrigin, bounds=[[-5.12, 5.12]] * 6)
    assert np.all(np.diff(r.gbest) <= 0)
    np.testing.assert_array_equal(r.gbest, np.minimum.accumulate(r.fitness.min(axis=1)))
    assert r.best_fitness == r.gbest[-1] == rastrigin(r.best_position[None])[0]
    np.testing.assert_array_equal(r.best_fitness_iter, r.fitness.min(axis=1))


@pytest.mark.parametrize("variant", VARIANTS)
def test_fitness_called_once_per_iteration_with_whole_swarm(variant):
    shapes = []

    def counting(x):
        shapes.append(x.shape)
        return shifted_sphere(x)

    r = run(variant, fitness=counting, particles=12, iterations=17)
    assert shapes == [(12, 6)] * 17
    assert r.evaluations == 12 * 17
    assert r.positions.shape == (17, 12, 6) and r.fitness.shape == (17, 12)
    for name in ("gbest", "mean_fitness", "best_fitness_iter", "w", "c1", "c2",
                 "mean_abs_velocity", "diversity"):
        assert getattr(r, name).shape == (17,), name
    assert r.fitness_time > 0 and r.optimiser_time > 0


def test_de_stops_early_only_when_energies_are_identical():
    r = run("de", fitness=lambda x: np.ones(len(x)))
    assert r.evaluations == 2 * 20  # scipy's convergence test std(E) <= 0 fires after one generation
    assert r.gbest.shape == (2,) and r.positions.shape == (2, 20, 6)


def test_callback_sees_every_iteration():
    seen = []
    r = optimise("classic", shifted_sphere, BOX6, Budget(particles=10, iterations=8),
                 np.random.default_rng(0), callback=lambda k, rec: seen.append((k, rec)))
    assert [k for k, _ in seen] == list(range(8))
    assert [rec.gbest for _, rec in seen] == list(r.gbest)
    assert seen[-1][1].evaluations == 80


@pytest.mark.parametrize("schedule, first, last", [("decreasing", "w_max", "w_min"),
                                                   ("printed", "w_min", "w_max")])
def test_tviw_schedules(schedule, first, last):
    cfg = PSOConfig(variant="tviw", tviw_schedule=schedule)
    r = optimise(cfg, shifted_sphere, BOX6, Budget(particles=5, iterations=40), np.random.default_rng(0))
    w = r.w[1:]  # row 0: no step produced the initial swarm
    assert math.isnan(r.w[0])
    steps = np.diff(w)
    assert np.all(steps <= 0) if schedule == "decreasing" else np.all(steps >= 0)
    assert w[0] == pytest.approx(getattr(cfg, first), abs=1e-12)
    assert w[-1] == pytest.approx(getattr(cfg, last), abs=1e-12)
    np.testing.assert_array_equal(r.c1[1:], 2.0)
    if schedule == "printed":  # eq as printed: w = w_max - (w_max - w_min) cos(pi k / 2N)
        k = np.arange(39)
        np.testing.assert_allclose(w, 0.9 - 0.4 * np.cos(np.pi * k / (2 * 38)))


@pytest.mark.parametrize("seed", range(3))
def test_sapso_coefficients(seed):
    cfg = PSOConfig(variant="sapso")
    r = optimise(cfg, rastrigin, [[-5.12, 5.12]] * 6, Budget(particles=30, iterations=60), np.random.default_rng(seed))
    w, c1, c2 = r.w[1:], r.c1[1:], r.c2[1:]
    assert np.all((w >= cfg.w_min) & (w <= cfg.w_max))
    # the clamp bounds V-bar by V_max, so 1 - exp(-V-bar/V_max) <= 1 - 1/e
    assert np.all(w <= cfg.w_min + (cfg.w_max - cfg.w_min) * (1 - math.exp(-1)) + 1e-12)
    np.testing.assert_allclose(c1 + c2, cfg.alpha)
    assert np.all((c1 >= 0) & (c1 <= cfg.alpha))
    # coefficients of step k follow from the velocity the swarm carried at iteration k (eq 22)
    s = 1 - np.exp(-r.mean_abs_velocity[:-1] / velocity_limit(np.array([[-5.12, 5.12]] * 6), cfg).mean())
    np.testing.assert_allclose(c1, cfg.alpha * s)


def test_classic_pso_is_outside_poli_region_and_bounded_only_by_the_clamp():
    # Paper's coefficients: w = 0.6 (classic), w in [0.5, 0.9] (TVIW) with c1 + c2 = 4.
    assert not poli_stable(0.6, 2.0, 2.0)  # 4 > 24 (1 - 0.36) / 4 = 3.84
    assert not poli_stable(0.9, 2.0, 2.0) and poli_stable(0.6, 1.49, 1.49)
    # Stagnation (pbest = +1, gbest = -1 fixed), no position bounds: 4000 1-D particles, 2000 steps.
    n, box = 4000, np.array([[-1.0, 1.0]])

    def worst_excursion(w, v_max):
        rng = np.random.default_rng(0)
        sw = Swarm(rng.uniform(-1, 1, (n, 1)), np.zeros((n, 1)), np.ones((n, 1)), np.zeros(n),
                   -np.ones(1), 0.0, box)
        worst = 0.0
        for _ in range(2000):
            v = update_velocity(sw, w, 2.0, 2.0, np.array([v_max]), rng)
            sw = Swarm(sw.position + v, v, sw.pbest_pos, sw.pbest_cost, sw.gbest_pos, 0.0, box)
            worst = max(worst, float(np.abs(sw.position).max()))
        return worst

    assert worst_excursion(0.6, np.inf) > 100  # heavy-tailed excursions (order-2 unstable)
    assert worst_excursion(0.6, 0.4) < 2.0  # clamp 0.2 * width keeps it near the attractors
    assert worst_excursion(0.9, 0.4) < 2.0
    assert worst_excursion(0.9, np.inf) > 1e20  # TVIW's first steps, unclamped: divergence


# --------------------------------------------------------------------------- non-finite fitness


@pytest.mark.parametrize("variant", VARIANTS)
def test_non_finite_fitness_is_worst_counted_and_never_gbest(variant):
    def holey(x):  # optimum (0.3, ...) lies in a region that returns NaN / -inf / +inf
        f = shifted_sphere(x)
        f[x[:, 0] < 0.4] = np.nan
        f[x[:, 1] < 0.2] = -np.inf
        f[x[:, 2] > 0.9] = np.inf
        return f

    r = run(variant, fitness=holey)
    bad = ~np.isfinite(r.fitness)
    assert bad.any() and r.nan_count == int(bad.sum())
    assert np.isfinite(r.best_fitness) and r.best_position[0] >= 0.4 and r.best_position[1] >= 0.2
    assert r.best_fitness == holey(r.best_position[None])[0]
    assert np.all(np.isfinite(r.gbest[np.isfinite(r.gbest)])) and np.all(r.gbest > -np.inf)


@pytest.mark.parametrize("variant", VARIANTS)
def test_all_nan_fitness(variant):
    r = run(variant, fitness=lambda x: np.full(len(x), np.nan), iterations=3)
    assert r.best_fitness == np.inf and r.nan_count == r.evaluations
    assert np.all(np.isnan(r.mean_fitness))


def test_nan_policy_raise():
    with pytest.raises(ValueError, match="non-finite"):
        run("classic", fitness=lambda x: np.full(len(x), np.nan), nan_policy="raise")


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("kwargs, match", [
    ({"variant": "pso"}, r"variant must be one of \('classic', 'tviw', 'sapso'\)"),
    ({"w_min": 0.9, "w_max": 0.5}, "w_min must be < w_max"),
    ({"w_max": 1.5}, r"w_max must lie in \[0.0, 1.2\]"),
    ({"w_min": -0.1}, r"w_min must lie in \[0.0, 1.2\]"),
    ({"w": 2.0}, r"w must lie in \[0.0, 1.2\]"),
    ({"c1": -1.0}, "c1 must lie in"),
    ({"c2": float("nan")}, "c2 must be a finite real"),
    ({"alpha": 0.0}, r"alpha must lie in \(0.0, inf\]"),
    ({"v_max_fraction": 0.0}, r"v_max_fraction must lie in \(0.0, 1.0\]"),
    ({"v_max_fraction": 1.5}, r"v_max_fraction must lie in \(0.0, 1.0\]"),
    ({"tviw_schedule": "up"}, r"tviw_schedule must be one of \('decreasing', 'printed'\)"),
    ({"boundary": "wrap"}, r"boundary must be one of \('clip', 'reflect', 'random'\)"),
])
def test_config_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PSOConfig(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"nan_policy": "ignore"}, "nan_policy must be one of"),
    ({"particles": 0}, "particles must be an integer >= 1"),
    ({"iterations": -3}, "iterations must be an integer >= 1"),
    ({"iterations": 2.5}, "iterations must be an integer >= 1"),
    ({"particles": True}, "particles must be an integer >= 1"),
])
def test_budget_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Budget(**kwargs)


def test_de_needs_five_particles():
    with pytest.raises(ValueError, match="particles must be >= 5"):
        run("de", particles=4)


@pytest.mark.parametrize("bounds, match", [
    ([[0.0, 1.0], [1.0, 1.0]], r"low must be < high, violated in dimension\(s\) \[1\]"),
    ([[0.0, 1.0], [2.0, 1.0]], r"low must be < high"),
    ([0.0, 1.0], r"bounds must have shape \(D, 2\)"),
    ([[0.0, np.inf]], "bounds must be finite"),
])
def test_bad_bounds(bounds, match):
    with pytest.raises(ValueError, match=match):
        optimise("classic", shifted_sphere, bounds, Budget(), np.random.default_rng(0))


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("out", [lambda x: shifted_sphere(x)[:, None], lambda x: shifted_sphere(x)[1:],
                                 lambda x: np.float64(1.0)])
def test_wrong_fitness_shape(variant, out):
    with pytest.raises(ValueError, match=r"fitness must return shape \(20,\) for a batch of shape "
                                         r"\(20, 6\), got"):
        run(variant, fitness=out)


def test_rng_and_config_types():
    with pytest.raises(TypeError, match="rng must be a numpy.random.Generator"):
        optimise("classic", shifted_sphere, BOX6, Budget(), 0)
    with pytest.raises(TypeError, match="config must be a variant name or an optimiser config"):
        optimise({"variant": "classic"}, shifted_sphere, BOX6, Budget(), np.random.default_rng(0))
    with pytest.raises(TypeError, match="budget must be"):
        optimise("classic", shifted_sphere, BOX6, 5000, np.random.default_rng(0))
    with pytest.raises(ValueError, match="variant must be one of"):
        optimise("nope", shifted_sphere, BOX6, Budget(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="variant must be one of"):
        coefficients("de", 0, None, PSOConfig(), 10)


# --------------------------------------------------------------------------- properties


@settings(max_examples=40, deadline=None)
@given(
    box=st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(1e-6, 1e6)), min_size=1, max_size=5),
    variant=st.sampled_from(VARIANTS),
    boundary=st.sampled_from(BOUNDARIES),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_positions_inside_arbitrary_boxes(box, variant, boundary, seed):
    bounds = np.array([[low, low + width] for low, width in box])
    bounds = bounds[bounds[:, 0] < bounds[:, 1]]  # width may vanish in float arithmetic
    if not len(bounds):
        return
    centre = bounds.mean(axis=1) + 2 * (bounds[:, 1] - bounds[:, 0])  # optimum outside the box
    r = optimise(make_config(variant, boundary=boundary), lambda x: np.sum((x - centre) ** 2, axis=1), bounds,
                 Budget(particles=6, iterations=5), np.random.default_rng(seed))
    assert np.all(r.positions >= bounds[:, 0]) and np.all(r.positions <= bounds[:, 1])
    assert np.all(r.best_position >= bounds[:, 0]) and np.all(r.best_position <= bounds[:, 1])
    assert r.evaluations == 30 and np.all(np.diff(r.gbest) <= 0)
    assert np.all((r.diversity >= 0) & (r.diversity <= 1))
