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

Against PySwarms (issue 21): the classic PSO's own time per iteration is at most 1.5x that of
PySwarms' GlobalBestPSO with the same settings (50 particles x 100 iterations, D = 6, w = 0.6,
c1 = c2 = 2, velocity clamp 0.2 x range, positions clipped to the box and that velocity zeroed),
fitness time excluded from both; the runs alternate, ratio of medians. Needs PySwarms
(``pip install --no-deps pyswarms==1.3.0``: its other requirements are installed already;
skipped without it):

    pytest benchmarks/bench_pso.py -k pyswarms --benchmark-only -p no:cacheprovider -s
"""

from __future__ import annotations

import logging
import statistics
import time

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


def pyswarms_overhead(ps, seed: int, budget: Budget) -> float:
    """PySwarms' GlobalBestPSO's own seconds per iteration with the classic PSO's settings."""
    np.random.seed(seed)  # PySwarms draws from numpy's global state
    low, high = PAPER_BOUNDS[:, 0], PAPER_BOUNDS[:, 1]
    v_max = 0.2 * float(high[0] - low[0])
    opt = ps.single.GlobalBestPSO(n_particles=budget.particles, dimensions=len(low),
                                  options={"c1": 2.0, "c2": 2.0, "w": 0.6}, bounds=(low, high),
                                  velocity_clamp=(-v_max, v_max), bh_strategy="nearest", vh_strategy="zero")
    inside = [0.0]

    def fitness(x):
        t0 = time.perf_counter()
        y = cheap_fitness(x)
        inside[0] += time.perf_counter() - t0
        return y

    t0 = time.perf_counter()
    opt.optimize(fitness, iters=budget.iterations, verbose=False)
    return (time.perf_counter() - t0 - inside[0]) / budget.iterations


def test_pso_overhead_against_pyswarms(benchmark):
    ps = pytest.importorskip("pyswarms")
    logging.disable(logging.INFO)  # PySwarms logs every run
    budget = Budget(particles=50, iterations=100)

    def ours(seed):
        return optimise("classic", cheap_fitness, PAPER_BOUNDS, budget, np.random.default_rng(seed)).optimiser_time \
            / budget.iterations

    def compare(rounds=15, runs=10):
        for seed in range(3):  # warm-up
            ours(seed), pyswarms_overhead(ps, seed, budget)
        a, b = [], []
        for _ in range(rounds):  # alternating, each the median of ``runs`` runs
            a.append(statistics.median(ours(s) for s in range(runs)))
            b.append(statistics.median(pyswarms_overhead(ps, s, budget) for s in range(runs)))
        return a, b

    try:
        a, b = benchmark.pedantic(compare, rounds=1, iterations=1)
    finally:
        logging.disable(logging.NOTSET)
    ratio = statistics.median(a) / statistics.median(b)
    span = sorted(x / y for x, y in zip(a, b))
    benchmark.extra_info.update(ours_ms_per_iteration=1e3 * statistics.median(a),
                                pyswarms_ms_per_iteration=1e3 * statistics.median(b), ratio=ratio)
    print(f"\nclassic PSO {1e3 * statistics.median(a):.3f} ms/iteration ({1e3 * min(a):.3f}-{1e3 * max(a):.3f}), "
          f"PySwarms {1e3 * statistics.median(b):.3f} ms/iteration ({1e3 * min(b):.3f}-{1e3 * max(b):.3f}); "
          f"ratio {ratio:.2f}x (per round {span[0]:.2f}-{span[-1]:.2f}), {len(a)} rounds")
    assert ratio <= 1.5
