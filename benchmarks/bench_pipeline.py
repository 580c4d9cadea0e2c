"""The default sweep at the paper budget, end to end, and the share of recording + writing in a job.

Run (the file is passed explicitly, so the default ``python_files = test_*.py`` does not matter):

    pytest benchmarks/bench_pipeline.py --benchmark-only -p no:cacheprovider -s

What is timed: ``python -m pso_payload.run -m variant=classic,tviw,sapso`` (paper layout, seed 0,
50 particles x 100 iterations = 15,000 closed-loop flights) as a subprocess, from start-up to exit,
with the basic launcher (jobs one after the other, numba on every core) and with
``hydra/launcher=joblib`` (2 workers, numba threads = cores // 2 each). Claims checked: the sweep
completes in <= 60 s on a 2-core machine; recording and writing (the recorded re-flight of the
best gains, the four Parquet files, summary.json and recording.rrd) add < 5 % to a job. The shares
come from each job's own timings (summary.json: ``replay_time_s``, ``parquet_time_s``,
``recording_time_s``); the rest of a job is the optimisation (``optimise_time_s``).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from pso_payload.pipeline.jobdir import read_summary

SWEEP = ["-m", "variant=classic,tviw,sapso", "job.progress=false"]
LIMIT_S = 60.0
OVERHEAD_LIMIT = 0.05


def _sweep(out: Path, extra=()) -> float:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "pso_payload.run", *SWEEP, *extra, f"hydra.sweep.dir={out}"],
                       capture_output=True, text=True, timeout=1800)
    wall = time.perf_counter() - t0
    assert p.returncode == 0, p.stderr[-3000:]
    return wall


def _report(benchmark, out: Path, wall: float, label: str) -> None:
    jobs = sorted(out.glob("variant=*"))
    assert len(jobs) == 3
    rows = []
    for j in jobs:
        s = read_summary(j)
        assert s.complete and s.evaluations == 5000
        write = s.replay_time_s + s.parquet_time_s + s.recording_time_s
        rows.append((s.variant, s.wall_time_s, s.fitness_time_s, write, write / s.wall_time_s, s.J))
    share = max(r[4] for r in rows)
    benchmark.extra_info.update(sweep_wall_s=wall, jobs={r[0]: {"job_s": r[1], "fitness_s": r[2], "write_s": r[3],
                                                               "write_share": r[4], "J": r[5]} for r in rows},
                                max_write_share=share)
    print(f"\n{label}: sweep {wall:.1f} s (limit {LIMIT_S:.0f} s)")
    for v, job_s, fit_s, write_s, sh, J in rows:
        print(f"  {v:8s} job {job_s:6.2f} s  fitness {fit_s:6.2f} s  re-flight+write+record {write_s:5.3f} s "
              f"({100 * sh:.2f} %)  J {J:.6g}")
    assert share < OVERHEAD_LIMIT
    if wall > LIMIT_S:
        pytest.fail(f"{label}: sweep took {wall:.1f} s > {LIMIT_S:.0f} s")


def test_paper_sweep_basic_launcher(benchmark, tmp_path):
    out = tmp_path / "basic"
    wall = benchmark.pedantic(_sweep, args=(out,), rounds=1, iterations=1)
    _report(benchmark, out, wall, "basic launcher")


def test_paper_sweep_joblib_launcher(benchmark, tmp_path):
    out = tmp_path / "joblib"
    wall = benchmark.pedantic(_sweep, args=(out, ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]),
                              rounds=1, iterations=1)
    _report(benchmark, out, wall, "joblib launcher (2 workers)")


def test_per_flight_cost_of_a_job_next_to_the_kernel(benchmark, tmp_path):
    """Issue 11.3: a pipeline job's cost per flight against the same optimisation in-process (same budget, threads).

    The job (one ``python -m pso_payload.run`` process, classic PSO, default settings) is timed from start-up
    to exit and by its own wall time; the in-process run is ``optim.registry.optimise`` on
    ``sim.fitness.Fitness`` with the job's settings (what bench_closed_loop.py times).
    """
    import numpy as np

    from pso_payload.optim.base import Budget
    from pso_payload.optim.registry import optimise
    from pso_payload.sim.closed_loop import Setup
    from pso_payload.sim.fitness import Fitness
    from pso_payload.sim.layouts import make_layout
    from pso_payload.sim.settings import GAIN_BOUNDS

    fit = Fitness(make_layout("paper"), Setup())
    fit(np.full((2, 6), 0.5))  # compile / load the cache
    t0 = time.perf_counter()
    res = optimise("classic", fit, np.array([GAIN_BOUNDS] * 6), Budget(50, 100), np.random.default_rng(0))
    kernel = time.perf_counter() - t0
    out = tmp_path / "one"

    def job():
        t = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "pso_payload.run", "job.progress=false", f"hydra.run.dir={out}"],
                           capture_output=True, text=True, timeout=1800)
        assert p.returncode == 0, p.stderr[-3000:]
        return time.perf_counter() - t

    process = benchmark.pedantic(job, rounds=1, iterations=1)
    s = read_summary(out)
    assert s.J == res.best_fitness  # the same optimisation
    n = s.evaluations
    per = {"kernel (in-process optimise)": kernel / n, "job (its wall time)": s.wall_time_s / n,
           "process (start-up to exit)": process / n}
    benchmark.extra_info.update({k: v * 1e3 for k, v in per.items()})
    print()
    for k, v in per.items():
        print(f"  {k:30s} {v * 1e3:.3f} ms per flight ({v / per['kernel (in-process optimise)']:.3f} x the kernel's)")
