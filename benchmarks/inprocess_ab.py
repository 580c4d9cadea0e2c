"""Two versions of the flight kernel in one process, taking turns: CPU time per particle-step and the ratio.

    PYTHONPATH=<tree A>/src python benchmarks/inprocess_ab.py <tree B> [--flights 100] [--rounds 21] \
        [--threads 1] [--kernel lanes|scalar] [--planner NAME]

A is the ``pso_payload.sim`` on the path; B is ``<tree B>/src/pso_payload/sim`` copied into a temporary
directory as the top-level package ``sim_b`` (sim/ imports only itself, relatively). Both fly the uniform random
gains of bench_closed_loop.py on `paper` (each tree's own default kernel unless ``--kernel``), alternately in
every round, timed by ``time.process_time`` (CPU time of the process: a noisy host's stolen time counts less
than in wall time); the result is the median over the rounds of A's time over B's, with its range. Both must
give the same J, status and end time for every flight, bit for bit, or it stops. Each tree compiles into its
own keyed numba cache. ``--planner NAME`` flies the leader of A's ``conf/planner/NAME.yaml`` in both (its keys are
``LeaderParams`` fields, e.g. ``all``: issue 20's options); default: the default leader. Put the older tree on the path (A): a tree before a3dfe35 loaded second would wrap the
first tree's cache wrappers and wait on its own lock (this script hands numba's own methods to a tree from
a3dfe35 on, before either loads).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tree_b", help="a checkout whose src/pso_payload/sim is B")
    ap.add_argument("--flights", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=21)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--kernel", choices=("lanes", "scalar"), default=None, help="default: each tree's default")
    ap.add_argument("--planner", default=None, help="a conf/planner file of A (default: the default leader)")
    args = ap.parse_args()
    options = {}
    if args.planner is not None:
        import yaml

        conf = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src", "pso_payload", "conf", "planner")
        path = os.path.join(conf, f"{args.planner}.yaml")
        if not os.path.isfile(path):
            names = sorted(f[:-5] for f in os.listdir(conf) if f.endswith(".yaml"))
            sys.exit(f"inprocess_ab.py: --planner must be one of {names}, got {args.planner!r}")
        with open(path) as f:
            options = yaml.safe_load(f) or {}
    src = os.path.join(args.tree_b, "src", "pso_payload", "sim")
    if not os.path.isdir(src):
        sys.exit(f"inprocess_ab.py: tree_b must be a checkout with src/pso_payload/sim, got {args.tree_b!r}")
    tmp = tempfile.mkdtemp(prefix="inprocess_ab-")
    try:
        shutil.copytree(src, os.path.join(tmp, "sim_b"), ignore=shutil.ignore_patterns("__pycache__"))
        sys.path.insert(0, tmp)
        import numba
        from numba.core import caching

        cls = caching.IndexDataCacheFile  # numba's own cache methods, where sim/jit_cache.py (a3dfe35 on) finds them:
        setattr(cls, "_pso_payload_numba_methods", (cls._open_for_write, cls.save, cls._load_index, cls._load_data))

        import pso_payload.sim.closed_loop as a_loop
        import pso_payload.sim.layouts as a_layouts
        import pso_payload.sim.leader as a_leader
        import sim_b.closed_loop as b_loop
        import sim_b.layouts as b_layouts
        import sim_b.leader as b_leader

        numba.set_num_threads(args.threads)
        kw = {} if args.kernel is None else {"kernel": args.kernel}
        ka, kb = dict(kw, planner=a_leader.LeaderParams(**options)), dict(kw, planner=b_leader.LeaderParams(**options))
        sa, sb = a_layouts.make_layout("paper"), b_layouts.make_layout("paper")
        gains = np.random.default_rng(0).uniform(0.001, 1.0, (args.flights, 6))  # = bench_closed_loop.GAINS for 50
        ra, rb = a_loop.simulate(sa, gains, **ka), b_loop.simulate(sb, gains, **kb)
        for name in ("J", "status", "t_end"):
            if not np.array_equal(getattr(ra, name), getattr(rb, name)):
                sys.exit(f"inprocess_ab.py: A and B differ in {name}: not the same flights")
        steps = float(np.sum(np.round(ra.t_end / a_loop.Setup().sim.dt)))  # the default step both fly
        ta, tb = [], []
        for _ in range(args.rounds):
            t0 = time.process_time()
            a_loop.simulate(sa, gains, **ka)
            t1 = time.process_time()
            b_loop.simulate(sb, gains, **kb)
            t2 = time.process_time()
            ta.append(t1 - t0)
            tb.append(t2 - t1)
        r = np.array(ta) / np.array(tb)
        print(f"{args.flights} flights on 'paper', planner={args.planner or 'default'}, {args.threads} numba thread(s), {args.rounds} rounds: "
              f"A {np.median(ta) / steps * 1e9:.0f} ns, B {np.median(tb) / steps * 1e9:.0f} ns CPU a particle-step; "
              f"B is {np.median(r):.3f}x A (per round {r.min():.3f}-{r.max():.3f}); the same J, status, t_end")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
