"""Closed-loop speed (issue 2): run with

    python -m pytest benchmarks/bench_closed_loop.py --benchmark-only -s

Reports closed-loop particle-steps per second per core (numba on 1 thread) and on all cores for a
batch of 50 on the `paper` layout, and the wall time of one PSO-sized evaluation: 50 particles x
100 iterations = 5000 flights, driven by the classic PSO (the optimiser's own share is printed).
Targets: >= 1e6 particle-steps/s per core; 5000 flights < 20 s on the 2-core machine.
"""

import time

import numba
import numpy as np
import pytest

from pso_payload.optim.base import Budget
from pso_payload.optim.registry import optimise
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.fitness import make_fitness
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.gains import GAIN_BOUNDS
from pso_payload.sim.sim_config import SimConfig

SCENARIO = make_layout("paper")
GAINS = np.random.default_rng(0).uniform(0.001, 1.0, (50, 6))


def _steps(res, sim):
    return float(np.sum(np.round(res.t_end / sim.dt)))


@pytest.mark.parametrize("threads", [1, numba.config.NUMBA_NUM_THREADS])
def test_particle_steps_per_second(benchmark, threads):
    sim = SimConfig()
    simulate(SCENARIO, GAINS[:2], sim=sim)  # compile / load the cache
    prev = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        res = benchmark.pedantic(simulate, args=(SCENARIO, GAINS), kwargs={"sim": sim}, rounds=5, iterations=1)
    finally:
        numba.set_num_threads(prev)
    rate = _steps(res, sim) / benchmark.stats.stats.median
    benchmark.extra_info["particle_steps_per_s"] = rate
    benchmark.extra_info["per_core"] = rate / threads
    print(f"\n{threads} thread(s): {rate / 1e6:.2f} M particle-steps/s ({rate / threads / 1e6:.2f} M per core), "
          f"{_steps(res, sim):.0f} steps in the batch")


def test_pso_sized_evaluation(benchmark):
    fit = make_fitness(SCENARIO)
    fit(GAINS[:2])
    bounds = np.array([GAIN_BOUNDS] * 6)

    def run():
        return optimise("classic", fit, bounds, Budget(50, 100), np.random.default_rng(0))

    t0 = time.perf_counter()
    res = benchmark.pedantic(run, rounds=1, iterations=1)
    wall = time.perf_counter() - t0
    benchmark.extra_info.update(flights=res.evaluations, wall_s=wall, fitness_s=res.fitness_time,
                                optimiser_s=res.optimiser_time)
    print(f"\n{res.evaluations} flights in {wall:.1f} s (fitness {res.fitness_time:.1f} s, optimiser "
          f"{res.optimiser_time * 1e3:.0f} ms = {100 * res.optimiser_time / wall:.2f} %), best J {res.best_fitness:.0f}")
