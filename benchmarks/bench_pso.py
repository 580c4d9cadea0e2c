"""Optimiser overhead at paper size (50 particles x 100 iterations, D = 6).

Run (the file is passed explicitly, so the default ``python_files = test_*.py`` does not matter):

    pytest benchmarks/bench_pso.py --benchmark-only -p no:cacheprovider -s

Claim checked: the optimiser's own time is < 1 % of a PSO run whose fitness is a closed-loop
flight batch. A realistic fitness costs ~50 flights x ~10 ms = ~0.5 s per iteration (one call
per iteration); the fitness below is trivially cheap, so the run time is the optimiser's.
The target holds for the optimisers written here and for CMA-ES; Nevergrad's NGOpt spends far
more of its own time (measured: ~176 ms per batch of 50, ~35 % of a realistic fitness), which is
reported, not asserted: it is the library's cost, listed in the README. CMA-ES without restarts
may stop before the budget when pycma's own termination criteria fire (docs/model.md §7).
"""

from __future__ import annotations

import numpy as np
import pytest

from pso_payload.optim.base import Budget
from pso_payload.optim.registry import VARIANTS, optimise

PAPER_BOUNDS = np.array([[0.001, 1.0]] * 6)  # [k_mx, k_my, k_mz, k_tx, k_ty, k_tz]
REALISTIC_FITNESS_S_PER_ITER = 50 * 10e-3  # 50 flights x ~10 ms, one call per iteration


def cheap_fitness(x: np.ndarray) -> np.ndarray:
    return np.sum((x - 0.3) ** 2, axis=1)


@pytest.mark.parametrize("variant", VARIANTS)
def test_optimiser_overhead_paper_size(benchmark, variant):
    budget = Budget(particles=50, iterations=100)
    seeds = iter(range(10**6))
    result = benchmark(lambda: optimise(variant, cheap_fitness, PAPER_BOUNDS, budget,
                                        np.random.default_rng(next(seeds))))
    assert result.evaluations == 50 * 100 or (variant == "cmaes" and result.evaluations < 50 * 100)
    per_iter = result.optimiser_time / budget.iterations
    ratio = per_iter / REALISTIC_FITNESS_S_PER_ITER
    benchmark.extra_info.update(optimiser_ms_per_iteration=1e3 * per_iter,
                                fitness_ms_per_iteration=1e3 * result.fitness_time / budget.iterations,
                                ratio_to_realistic_fitness=ratio)
    print(f"\n{variant}: optimiser {1e3 * per_iter:.3f} ms/iteration "
          f"(fitness {1e3 * result.fitness_time / budget.iterations:.3f} ms/iteration); "
          f"vs 0.5 s/iteration closed-loop fitness: {100 * ratio:.4f} %")
    if variant != "ngopt":
        assert ratio < 0.01
