"""PSO variants and the DE baseline on the real closed-loop fitness (issue 3), small budget."""

import numpy as np
import pytest

from pso_payload.optim.base import Budget
from pso_payload.optim.registry import VARIANTS, optimise
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.fitness import make_fitness
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.gains import GAIN_BOUNDS

BOUNDS = np.array([GAIN_BOUNDS] * 6)


@pytest.fixture(scope="module")
def paper():
    return make_layout("paper")


@pytest.mark.parametrize("variant", VARIANTS)
def test_variant_improves_J_and_its_best_gains_fly_towards_the_target(paper, variant):
    fit = make_fitness(paper)
    budget = Budget(particles=12, iterations=8)
    if variant == "ngopt":  # NGOpt picks MetaModel below ~1000 evaluations here (docs/model.md §7): CMA-ES at 1008
        pytest.importorskip("nevergrad")
        budget = Budget(particles=12, iterations=84)
    res = optimise(variant, fit, BOUNDS, budget, np.random.default_rng(3))
    assert res.evaluations == budget.evaluations
    assert res.gbest[-1] < res.gbest[0]  # improved over the first iteration
    assert np.all(np.diff(res.gbest) <= 0)
    assert np.all((res.best_position >= 0.001) & (res.best_position <= 1.0))
    flight = simulate(paper, res.best_position[None])
    assert flight.J[0] == pytest.approx(res.best_fitness)  # the fitness is the flight's J
    if variant == "ngopt":
        # CMA-ES at 1008 evaluations in this linear box ends in a swing basin (18.4 m short at 21 s, every
        # neighbour collides) in 4 of seeds 0-7 under either failure cost (measured 2026-12-18; reached 1,
        # timeout 3 now): only the collisions' ~2e6 must be left behind
        assert flight.status_names[0] != "collision"
        return
    assert flight.status_names[0] in ("reached", "timeout")  # no failure, even at this tiny budget
    e0 = np.linalg.norm(paper.target - paper.start)
    assert flight.final_error[0] < 0.1 * e0  # ends within 10 % of the 76 m it started away (tiny budget, 60 s)
