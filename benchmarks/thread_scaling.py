"""Closed-loop speed at 1 .. all numba threads, wall time (the lane kernel's threads share its flights):

    python benchmarks/thread_scaling.py [--flights 50,200] [--batches 15]

For each batch size, bench_closed_loop's gain vectors (uniform in [0.001, 1], seed 0, extended to the size) on
`paper`: the median wall time of ``--batches`` calls of ``simulate`` per thread count, printed as particle-steps/s.
Run it in each tree with ``PYTHONPATH=<tree>/src``, alternating, with nothing else running.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.layouts import make_layout
from pso_payload.sim.sim_config import SimConfig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--flights", default="50,200", help="comma-separated batch sizes")
    ap.add_argument("--batches", type=int, default=15, help="timed calls per batch size and thread count")
    a = ap.parse_args(argv)
    scenario, sim = make_layout("paper"), SimConfig()
    out = []
    for n in (int(x) for x in a.flights.split(",") if x):
        gains = np.random.default_rng(0).uniform(0.001, 1.0, (n, 6))
        res = simulate(scenario, gains, sim=sim)  # compile or load the kernels; the batch's step count
        steps = float(np.sum(np.round(res.t_end / sim.dt)))
        for threads in range(1, numba.config.NUMBA_NUM_THREADS + 1):
            numba.set_num_threads(threads)
            walls = []
            for _ in range(a.batches):
                t0 = time.perf_counter()
                simulate(scenario, gains, sim=sim)
                walls.append(time.perf_counter() - t0)
            out.append(f"{n} flights, {threads} thread(s): {steps / np.median(walls) / 1e6:.2f} M particle-steps/s")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
