"""The baselines of issue 10 (CMA-ES, random, LHS, NGOpt) against the libraries' own behaviour, and
what every variant promises: reproducible by seed, the budget exactly, the box respected.

Benchmarks are shifted sphere, Rastrigin and Rosenbrock in 6-D inside the paper's gain box
[0.001, 1]^6 (minimum 0 at SHIFT). Budgets are small; NGOpt runs at 6 x 170 = 1020 evaluations,
where it picks CMA-ES (below that it picks MetaModel, see test_ngopt_refuses_a_broken_metamodel_choice).
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from scipy.stats import qmc

from pso_payload.optim import cmaes, ngopt
from pso_payload.optim.base import Budget
from pso_payload.optim.cmaes import CMAESConfig
from pso_payload.optim.registry import VARIANTS, optimise

BOX = np.array([[0.001, 1.0]] * 6)
SHIFT = np.array([0.31, 0.62, 0.17, 0.45, 0.83, 0.26])
FIELDS = ("positions", "fitness", "exact", "gbest", "mean_fitness", "best_fitness_iter", "w", "c1", "c2",
          "mean_abs_velocity", "diversity", "best_position")


def sphere(x):
    return np.sum((x - SHIFT) ** 2, axis=1)


def rastrigin(x):
    z = 5.12 * (x - SHIFT) / 0.9
    return 10 * x.shape[1] + np.sum(z * z - 10 * np.cos(2 * np.pi * z), axis=1)


def rosenbrock(x):
    z = 4 * (x - SHIFT) + 1
    return np.sum(100 * (z[:, 1:] - z[:, :-1] ** 2) ** 2 + (1 - z[:, :-1]) ** 2, axis=1)


class Counting:
    """Counts fitness calls and the points of each."""

    def __init__(self, f=sphere):
        self.f, self.sizes = f, []

    def __call__(self, x):
        assert x.ndim == 2 and x.shape[1] == BOX.shape[0]
        self.sizes.append(len(x))
        return self.f(x)


def budget_of(variant: str) -> Budget:
    if variant == "ngopt":
        pytest.importorskip("nevergrad")
        return Budget(particles=6, iterations=170)
    return Budget(particles=8, iterations=20)


def run(variant, fitness=sphere, seed=3, budget=None, bounds=BOX, config=None):
    return optimise(config or variant, fitness, bounds, budget or budget_of(variant), np.random.default_rng(seed))


def equal(a, b) -> bool:
    return all(np.array_equal(getattr(a, n), getattr(b, n), equal_nan=True) for n in FIELDS)


# --------------------------------------------------------------------------- every variant


@pytest.mark.parametrize("variant", VARIANTS)
def test_same_seed_is_bitwise_identical_and_independent_of_numpys_global_state(variant):
    np.random.seed(1)
    a = run(variant, rastrigin)
    np.random.seed(2)  # pycma and nevergrad must not draw from numpy's global state
    b = run(variant, rastrigin)
    assert equal(a, b) and a.best_fitness == b.best_fitness
    c = run(variant, rastrigin, seed=4)
    assert not np.array_equal(a.positions, c.positions)


@pytest.mark.parametrize("variant", VARIANTS)
def test_budget_is_exact(variant):
    b = budget_of(variant)
    f = Counting()
    r = run(variant, f, budget=b)
    assert f.sizes == [b.particles] * b.iterations
    assert r.evaluations == b.evaluations and r.positions.shape == (b.iterations, b.particles, 6)
    assert len(r.gbest) == b.iterations and np.all(np.diff(r.gbest) <= 0)
    assert r.best_fitness == r.gbest[-1] == pytest.approx(float(sphere(r.best_position[None])[0]), abs=0)


@pytest.mark.parametrize("variant", VARIANTS)
def test_bounds_are_respected_in_an_uneven_box_with_the_optimum_outside(variant):
    box = np.array([[-5.0, 2.0], [0.001, 1.0], [10.0, 1000.0], [-1e-3, 1e-3], [0.0, 1.0], [3.0, 4.0]])
    outside = np.array([5.0, -1.0, 0.0, 1.0, 2.0, 10.0])
    r = run(variant, lambda x: np.sum((x - outside) ** 2, axis=1), bounds=box)
    pos = r.positions.reshape(-1, 6)
    assert np.all(pos >= box[:, 0]) and np.all(pos <= box[:, 1])
    assert np.all((r.best_position >= box[:, 0]) & (r.best_position <= box[:, 1]))


@pytest.mark.parametrize("variant", ("cmaes", "random", "lhs", "ngopt"))
def test_all_nan_fitness_is_counted_and_never_best(variant):
    b = budget_of(variant) if variant != "ngopt" else Budget(particles=6, iterations=4)
    r = run(variant, lambda x: np.full(len(x), np.nan), budget=b)
    assert r.nan_count == r.evaluations and r.best_fitness == np.inf
    assert np.all(np.isnan(r.fitness)) and np.all(np.isinf(r.gbest))
    assert r.evaluations <= b.evaluations


@pytest.mark.parametrize("variant, tolerance", [("cmaes", 1e-6), ("random", 0.15), ("lhs", 0.15), ("ngopt", 1e-6)])
def test_reaches_a_sensible_value_on_the_sphere(variant, tolerance):
    b = Budget(particles=16, iterations=60) if variant != "ngopt" else budget_of("ngopt")
    best = [run(variant, sphere, seed=s, budget=b).best_fitness for s in range(3 if variant != "ngopt" else 1)]
    assert np.median(best) <= tolerance
    # and better than the first batch: the search does something
    assert all(v < run(variant, sphere, seed=s, budget=Budget(b.particles, 1)).best_fitness for s, v in enumerate(best))


# --------------------------------------------------------------------------- CMA-ES against pycma


def direct_pycma(f, seed, popsize, generations, x0=0.5, sigma0=0.25, options=None):
    """pycma's own ask/tell loop with pycma's own seeding (numpy's global state), in the unit cube."""
    import cma

    state = np.random.get_state()
    try:
        es = cma.CMAEvolutionStrategy(np.full(6, x0) if np.isscalar(x0) else x0, sigma0,
                                      {"popsize": popsize, "bounds": [0, 1], "seed": seed, "verbose": -9,
                                       "verb_log": 0, "verb_disp": 0, **(options or {})})
        points = []
        for _ in range(generations):
            if es.stop():
                break
            u = es.ask()
            x = np.clip(0.001 + np.array(u) * 0.999, 0.001, 1.0)
            points.append(x)
            es.tell(u, f(x).tolist())
        return np.array(points), es
    finally:
        np.random.set_state(state)


@pytest.mark.parametrize("f", (sphere, rastrigin, rosenbrock))
def test_cmaes_equals_direct_pycma_with_the_same_seed(f):
    r = run("cmaes", f, seed=2, budget=Budget(particles=16, iterations=60))
    seed = r.info["runs"][0]["seed"]
    points, es = direct_pycma(f, seed, 16, 60)
    assert points.shape == r.positions.shape and np.array_equal(points, r.positions)
    assert r.best_fitness == float(np.min(f(points.reshape(-1, 6))))
    assert r.info["runs"][0]["generations"] == es.countiter == 60


def test_cmaes_settings_reach_pycma():
    cfg = CMAESConfig(sigma0=0.1, x0=0.2)
    r = run("cmaes", sphere, seed=5, budget=Budget(particles=10, iterations=15), config=cfg)
    points, _ = direct_pycma(sphere, r.info["runs"][0]["seed"], 10, 15, x0=0.2, sigma0=0.1)
    assert np.array_equal(points, r.positions)


def flat(x):
    return np.ones(len(x))


def test_cmaes_stops_early_without_restarts_and_records_the_calls_made():
    f = Counting(flat)
    r = run("cmaes", f, budget=Budget(particles=4, iterations=50))
    assert r.info["stopped_early"] and r.info["runs"][0]["stop"]  # pycma says why (tolfun here)
    assert len(f.sizes) == len(r.gbest) == r.info["runs"][0]["calls"] < 50 and set(f.sizes) == {4}
    assert r.evaluations == 4 * len(f.sizes)


@pytest.mark.parametrize("mode", cmaes.RESTART_MODES)
def test_cmaes_restarts_stay_within_the_budget_in_full_batches(mode):
    f = Counting(flat)
    b = Budget(particles=4, iterations=40)
    r = run("cmaes", f, budget=b, config=CMAESConfig(restarts=6, restart_mode=mode))
    runs = r.info["runs"]
    assert len(runs) > 1 and set(f.sizes) == {4} and len(f.sizes) <= 40
    assert sum(x["calls"] for x in runs) == len(f.sizes) == r.evaluations // 4
    assert all(x["popsize"] % 4 == 0 for x in runs)
    if mode == "ipop":
        assert [x["popsize"] for x in runs] == [4 * 2 ** i for i in range(len(runs))]
    else:
        assert any(x["regime"] == "small" for x in runs[1:]) and any(x["regime"] == "large" for x in runs)
        assert all(x["sigma0"] <= 0.25 for x in runs)
    # a restart is pycma's own run from its recorded mean, step size, popsize and seed
    second = runs[1]
    k0, m = second["first_call"], second["popsize"] // 4
    points, _ = direct_pycma(flat, second["seed"], second["popsize"], second["generations"], x0=np.array(second["x0"]),
                             sigma0=second["sigma0"],
                             options={"maxiter": second["maxiter"]} if second["maxiter"] else None)
    mine = r.positions[k0:k0 + m * second["generations"]].reshape(points.shape)
    assert np.array_equal(points, mine)


def test_cmaes_uses_the_whole_budget_with_restarts_and_cuts_the_last_generation():
    f = Counting(flat)
    r = run("cmaes", f, budget=Budget(particles=4, iterations=25), config=CMAESConfig(restarts=20))
    assert len(f.sizes) == 25 and r.evaluations == 100 and not r.info["stopped_early"]


def test_cmaes_config_names_the_setting():
    for kwargs, name in (({"sigma0": 0}, "sigma0"), ({"x0": 1.5}, "x0"), ({"restarts": -1}, "restarts"),
                         ({"restart_mode": "lipop"}, "restart_mode")):
        with pytest.raises(ValueError, match=name):
            CMAESConfig(**kwargs)
    with pytest.raises(ValueError, match="particles must be >= 2"):
        run("cmaes", budget=Budget(particles=1, iterations=3))


# --------------------------------------------------------------------------- random and LHS against numpy / scipy


def test_random_is_numpys_uniform_sampler():
    b = Budget(particles=8, iterations=20)
    r = run("random", budget=b, seed=11)
    expected = np.random.default_rng(11).uniform(BOX[:, 0], BOX[:, 1], size=(b.evaluations, 6))
    assert np.array_equal(r.positions.reshape(-1, 6), expected)
    assert r.best_fitness == float(np.min(sphere(expected)))


def test_lhs_is_one_scipy_latin_hypercube_of_the_whole_budget():
    b = Budget(particles=8, iterations=20)
    r = run("lhs", budget=b, seed=11)
    unit = qmc.LatinHypercube(d=6, scramble=True, rng=np.random.default_rng(11)).random(b.evaluations)
    expected = qmc.scale(unit, BOX[:, 0], BOX[:, 1])
    assert np.array_equal(r.positions.reshape(-1, 6), expected)
    strata = np.floor((expected - BOX[:, 0]) / (BOX[:, 1] - BOX[:, 0]) * b.evaluations).astype(int)
    for j in range(6):  # every coordinate: one point in each of the 160 strata
        assert sorted(strata[:, j]) == list(range(b.evaluations))


# --------------------------------------------------------------------------- NGOpt


def test_ngopt_records_its_choice():
    pytest.importorskip("nevergrad")
    r = run("ngopt")
    assert r.info["choice"] == "NGOpt > CMA > CMAbounded" and r.info["num_workers"] == 6
    assert r.info["budget"] == 1020
    choice, reason = ngopt.choice_for(6, Budget(particles=50, iterations=100))  # the paper's budget
    assert choice.startswith("NGOpt > Portfolio[") and "CMA" in choice and reason is None


def test_ngopt_refuses_a_broken_metamodel_choice_before_evaluating():
    pytest.importorskip("nevergrad")
    b = Budget(particles=50, iterations=10)
    choice, reason = ngopt.choice_for(6, b)
    assert choice == "NGOpt > MetaModel"
    if ngopt.metamodel_works():
        pytest.skip("this nevergrad/numpy pair runs MetaModel")
    f = Counting()
    with pytest.raises(ValueError, match="MetaModel fails") as e:
        run("ngopt", f, budget=b)
    assert f.sizes == [] and "5000" in str(e.value) and reason == str(e.value)
    tiny = Budget(particles=6, iterations=3)  # 18 <= 28 points: MetaModel never fits its surrogate
    assert ngopt.choice_for(6, tiny)[1] is None and run("ngopt", budget=tiny).evaluations == 18


def test_ngopt_without_nevergrad_names_the_extra(monkeypatch):
    from pso_payload.pipeline import config as C

    monkeypatch.setitem(sys.modules, "nevergrad", None)  # import nevergrad -> ImportError
    with pytest.raises(ValueError, match=r"pso-payload\[nevergrad\]"):
        run("ngopt", budget=Budget(particles=6, iterations=3))
    with pytest.raises(C.ConfigError, match=r"variant\.name.*pso-payload\[nevergrad\]"):
        C.build(C.compose(["variant=ngopt"]))
