"""Exact pruning (docs/model.md §12): flight time saved in a paper-budget classic PSO run on `paper`.

    python -m pytest benchmarks/bench_pruning.py --benchmark-only -p no:cacheprovider -s

Runs classic PSO (50 x 100, seed 0, default settings) with pruning off and on, counts the flown
particle-steps (sum of t_end / dt over every evaluation) and the wall time, checks that the two
runs are bitwise the same trajectory, and prints the ratios. The oracle share (steps in flights
whose final J exceeds their bound, what a perfect bound could skip) is printed next to them.
"""

import time

import numpy as np

from pso_payload.optim.base import Budget
from pso_payload.optim.registry import optimise
from pso_payload.sim.closed_loop import Setup
from pso_payload.sim.fitness import Fitness
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.gains import GAIN_BOUNDS

BOUNDS = np.array([GAIN_BOUNDS] * 6)


class Counting:
    """The fitness with a count of the flown particle-steps."""

    accepts_bound = True

    def __init__(self, setup):
        self.fit, self.dt = Fitness(make_layout("paper"), setup), setup.sim.dt
        self.steps = 0.0

    def __call__(self, x, bound=None):
        out = self.fit(x, bound) if bound is not None else self.fit(x)
        steps = np.round(np.atleast_2d(self.fit.last.t_end)[0] / self.dt)
        self.steps += float(steps.sum())
        return out


def run(pruning):
    f = Counting(Setup())
    t0 = time.perf_counter()
    res = optimise("classic", f, BOUNDS, Budget(50, 100, pruning=pruning), np.random.default_rng(0))
    return res, f.steps, time.perf_counter() - t0


def test_pruning_saves_flight_time(benchmark):
    run(True)  # compile / load the cache
    (off, s_off, w_off), (on, s_on, w_on) = benchmark.pedantic(lambda: (run(False), run(True)), rounds=1,
                                                               iterations=1)
    for name in ("positions", "gbest", "best_position"):
        assert np.array_equal(getattr(off, name), getattr(on, name)), name
    benchmark.extra_info.update(steps_off=s_off, steps_on=s_on, step_ratio=s_off / s_on, wall_off_s=w_off,
                                wall_on_s=w_on, wall_ratio=w_off / w_on, pruned=int(on.pruned.sum()))
    print(f"\npruning off: {s_off / 1e6:.2f} M steps in {w_off:.1f} s; on: {s_on / 1e6:.2f} M steps in {w_on:.1f} s "
          f"({int(on.pruned.sum())} of 5000 flights pruned); flight time ratio {s_off / s_on:.3f}, wall ratio "
          f"{w_off / w_on:.3f}; same trajectory bitwise")
