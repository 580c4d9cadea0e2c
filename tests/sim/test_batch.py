"""Scenarios x particles in one kernel call, exact pruning of hopeless flights, and the robust objective
(sim/closed_loop.py: simulate/pack, sim/fitness.py)."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pso_payload.optim.base import Budget
from pso_payload.optim.registry import optimise
from pso_payload.sim.closed_loop import Setup, pack, simulate
from pso_payload.sim.cost import CostConfig
from pso_payload.sim.fitness import Fitness, aggregate_costs, tail_count
from pso_payload.sim.gains import GAIN_BOUNDS
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.sim_config import SimConfig
from pso_payload.sim.statuses import COLLISION, FAILURES, PRUNED, STATUS

GAINS = np.random.default_rng(5).uniform(0.001, 1.0, (6, 6))
GAINS[0] = [0.006, 0.046, 0.936, 0.229, 0.995, 0.652]
# the good vector with other vertical gains: flights that do not fail on `paper`, so their running J grows
# to the end (J 12.7e3 - 15.2e3)
NEAR = np.tile(GAINS[0], (6, 1))
NEAR[:, 5] = [0.652, 0.05, 0.1, 0.2, 0.4, 1.0]
NEAR[:, 2] = [0.936, 0.1, 0.5, 0.9, 0.3, 0.7]
# cost=safe: a timeout is no failure there, so only the failures below carry the do-nothing penalty
SHORT = Setup(sim=dataclasses.replace(SimConfig(), horizon_mode="fixed", horizon=45.0), cost=CostConfig(kind="safe"))


@pytest.fixture(scope="module")
def scenarios():
    return [make_layout("paper"), make_layout("sparse"), make_layout("static", seed=4)]


def test_scenarios_x_particles_equal_separate_calls(scenarios):
    many = simulate(scenarios, GAINS, setup=SHORT, record=[0])
    assert many.J.shape == (3, 6) and set(many.trajectories) == {(0, 0), (1, 0), (2, 0)}
    for j, sc in enumerate(scenarios):
        one = simulate(sc, GAINS, setup=SHORT, record=[0])
        for name in ("J", "status", "t_end", "min_clearance", "max_swing", "final_error", "barrier"):
            np.testing.assert_array_equal(getattr(many, name)[j], getattr(one, name), err_msg=name)
        np.testing.assert_array_equal(many.trajectories[(j, 0)].quad_pos, one.trajectories[0].quad_pos)


def test_packed_scenarios_are_reused(scenarios):
    packed = pack(scenarios, SHORT)
    assert packed.size == 3 and packed.obstacles.shape[0] == 3
    assert list(packed.n_obstacles) == [s.obstacles.n for s in scenarios]
    a = simulate(None, GAINS, setup=SHORT, packed=packed)
    b = simulate(scenarios, GAINS, setup=SHORT)
    np.testing.assert_array_equal(a.J, b.J)


def test_pruning_stops_flights_above_their_bound_and_keeps_the_rest_exact(scenarios):
    sc = scenarios[0]
    G = np.vstack([GAINS, NEAR])
    exact = simulate(sc, G, setup=SHORT)
    bound = np.full(len(G), np.median(exact.J))
    bound[0] = np.inf
    pr = simulate(sc, G, setup=SHORT, bound=bound)
    hopeless = exact.J > bound
    pruned = pr.status == PRUNED
    assert pruned.any() and (~hopeless).sum() > 1
    assert np.all(hopeless[pruned])  # only flights whose exact J exceeds the bound are pruned ...
    assert np.all(pr.J[pruned] > bound[pruned]) and np.all(pr.J[pruned] <= exact.J[pruned])  # ... to a lower bound
    assert np.all(pr.t_end[pruned] < exact.t_end[pruned])
    # every other flight (within its bound, or failed before its running J passed it) is bitwise the same
    for name in ("J", "status", "t_end", "min_clearance"):
        np.testing.assert_array_equal(getattr(pr, name)[~pruned], getattr(exact, name)[~pruned])


def test_robust_objective_is_the_aggregate_over_the_same_scenarios_for_every_particle(scenarios):
    fit = Fitness(scenarios, SHORT, aggregate="mean")
    J = fit(GAINS)
    per = simulate(scenarios, GAINS, setup=SHORT).J  # (3, 6): the same 3 scenarios for every particle
    np.testing.assert_array_equal(J, per.mean(axis=0))
    worst = Fitness(scenarios, SHORT, aggregate="worst")(GAINS)
    np.testing.assert_array_equal(worst, per.max(axis=0))
    cvar = Fitness(scenarios, SHORT, aggregate="cvar", alpha=0.5)(GAINS)  # mean of the 2 largest of 3
    np.testing.assert_allclose(cvar, np.sort(per, axis=0)[-2:].mean(axis=0))


def test_a_collision_in_one_scenario_penalises_the_robust_objective(scenarios):
    fit = Fitness(scenarios, SHORT, aggregate="mean")
    fit(GAINS)
    status = np.atleast_2d(fit.last.status)
    failed = np.isin(status, [STATUS.index(s) for s in FAILURES])
    i = int(np.flatnonzero(failed.any(axis=0) & ~failed.all(axis=0))[0])  # fails somewhere, not everywhere
    J = np.atleast_2d(fit.last.J)
    ok = ~failed[:, i]
    # the failed scenario's J includes the do-nothing penalty |e0| T^2 / 2, larger than any successful J
    e0 = np.linalg.norm(scenarios[0].target - scenarios[0].start)
    assert J[failed[:, i], i].min() > e0 * SHORT.sim.horizon**2 / 2 > J[ok, i].max()
    assert fit(GAINS[i:i + 1])[0] > J[ok, i].mean()


@pytest.mark.parametrize("aggregate", ["mean", "cvar", "worst"])
def test_robust_pruning_bounds_are_rigorous(scenarios, aggregate):
    fit = Fitness(scenarios[:2], SHORT, aggregate=aggregate, alpha=0.6)
    exact = fit(NEAR)
    # bounds a per-flight bound of scale x bound can catch (the mean needs one flight above K x bound)
    bound = np.where(np.arange(len(NEAR)) % 2 == 0, 0.9 * exact / fit.scale, np.inf)
    ev = fit(NEAR, bound=bound)
    lower = ~ev.exact
    assert lower.any()
    assert np.all(ev.values[lower] > bound[lower]) and np.all(ev.values[lower] <= exact[lower] + 1e-9)
    np.testing.assert_array_equal(ev.values[~lower], exact[~lower])
    assert np.all(exact[lower] > bound[lower])


def test_pruned_optimisation_equals_the_unpruned_one_on_the_closed_loop(scenarios):
    """The bitwise-equality proof on the real fitness: classic PSO and DE, pruning on and off."""
    bounds = np.array([GAIN_BOUNDS] * 6)
    for variant in ("classic", "de"):
        runs = [optimise(variant, Fitness(scenarios[0], SHORT), bounds, Budget(10, 6, pruning=p),
                         np.random.default_rng(11)) for p in (False, True)]
        off, on = runs
        for name in ("positions", "gbest", "best_position"):
            np.testing.assert_array_equal(getattr(off, name), getattr(on, name), err_msg=f"{variant} {name}")
        assert on.pruned.sum() > 0 and off.pruned.sum() == 0


@settings(max_examples=50, deadline=None)
@given(k=st.integers(1, 12), n=st.integers(1, 5), alpha=st.floats(0.0, 0.95), seed=st.integers(0, 10**6))
def test_aggregates_on_synthetic_costs(k, n, alpha, seed):
    J = np.random.default_rng(seed).uniform(0, 100, (k, n))
    m = tail_count(k, "cvar", alpha)
    assert 1 <= m <= k and m == max(1, int(np.ceil((1 - alpha) * k - 1e-12)))
    np.testing.assert_allclose(aggregate_costs(J, "mean"), J.mean(axis=0))
    np.testing.assert_allclose(aggregate_costs(J, "worst"), J.max(axis=0))
    np.testing.assert_allclose(aggregate_costs(J, "cvar", alpha), np.sort(J, axis=0)[k - m:].mean(axis=0))
    assert np.all(aggregate_costs(J, "mean") <= aggregate_costs(J, "cvar", alpha) + 1e-9)
    assert np.all(aggregate_costs(J, "cvar", alpha) <= aggregate_costs(J, "worst") + 1e-9)


def test_bad_fitness_arguments():
    sc = make_layout("paper")
    with pytest.raises(ValueError, match="aggregate must be one of"):
        Fitness(sc, SHORT, aggregate="median")
    with pytest.raises(ValueError, match=r"alpha must be in \[0, 1\)"):
        Fitness(sc, SHORT, aggregate="cvar", alpha=1.0)
    with pytest.raises(ValueError, match="bound must not be NaN"):
        simulate(sc, GAINS[:1], setup=SHORT, bound=np.nan)
    assert COLLISION in [STATUS.index(s) for s in FAILURES]
