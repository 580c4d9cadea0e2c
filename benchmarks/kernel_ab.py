"""Before/after speed of the kernel on the literal paper setting: closed-loop particle-steps/s on 1 numba thread,
batch of 50 on `paper`, 7 rounds after a warm-up, J[0] printed (bitwise the same in every version).

Run it under each checkout's PYTHONPATH, interleaved, e.g. the first version (flat package, 3f46e09) and now:

    git worktree add --detach /tmp/v1 3f46e09
    for i in 1 2 3; do (cd /tmp/v1 && TAG=3f46e09 PYTHONPATH=/tmp/v1/src python $PWD/benchmarks/kernel_ab.py)
                       TAG=HEAD python benchmarks/kernel_ab.py; done
"""
import os
import time

import numba
import numpy as np

numba.set_num_threads(1)
G = np.random.default_rng(0).uniform(0.001, 1.0, (50, 6))
try:  # final tree: the literal preset
    from pso_payload.sim.closed_loop import simulate
    from pso_payload.sim.layouts import make_layout
    from pso_payload.sim.presets import paper_literal

    kw, tree = {"setup": paper_literal()}, "final"
except ImportError:
    try:  # issue-12 tree (subpackages, the literal setting as defaults)
        from pso_payload.sim.closed_loop import simulate
        from pso_payload.sim.layouts import make_layout

        kw, tree = {}, "subpackages"
    except ImportError:  # baseline 3f46e09 (flat package)
        from pso_payload.closed_loop import simulate
        from pso_payload.layouts import make_layout

        kw, tree = {}, "baseline"
sc = make_layout("paper")
r = simulate(sc, G, **kw)
dt = 0.01
rates = []
for _ in range(7):
    t0 = time.perf_counter()
    r = simulate(sc, G, **kw)
    w = time.perf_counter() - t0
    rates.append(float(np.sum(np.round(r.t_end / dt))) / w)
rates.sort()
print(f"{os.environ.get('TAG', tree)}: J[0]={r.J[0]!r} steps/s median {rates[3]/1e6:.3f} M range {rates[0]/1e6:.3f}-{rates[-1]/1e6:.3f} M",
      flush=True)
