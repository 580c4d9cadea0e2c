"""A job's memory, estimated before anything is allocated (``job.max_memory``, issue 24.9).

Measured on this project's job (peak RSS, ``/usr/bin/time -f %M``, quick experiment, 0.5 m flights so the
flights are short; docs/pipeline.md, Validation): about 300 MB for the interpreter, numba, pandas and rerun,
about 0.8 KB per particle (the swarm's records, the flight records of one batch, the pruning bounds) and about
0.36 KB per particle and iteration (the trace every particle leaves: positions, fitness, the Parquet table
built from it). :func:`estimate` rounds each up (:data:`BASE`, :data:`PER_PARTICLE`, :data:`PER_EVALUATION`,
:data:`PER_FLIGHT` per particle and training scenario), so it is an upper bound for the measured cases.
"""

from __future__ import annotations

import math
import os

BASE = 400e6  # [B] interpreter, numba, pandas, rerun (measured ~300 MB)
PER_PARTICLE = 1000.0  # [B] per particle (measured ~0.8 KB)
PER_EVALUATION = 400.0  # [B] per particle and iteration: the trace (measured ~0.36 KB)
PER_FLIGHT = 200.0  # [B] per particle and training scenario: the flight record, bound and slot of a batch
DEFAULT_SHARE = 0.8  # job.max_memory = null: this share of the machine's physical memory


class MemoryLimitError(ValueError):
    """The estimate exceeds job.max_memory (pipeline/config.py turns it into a ConfigError)."""


def physical_memory() -> float:
    """The machine's physical memory [B] (sysconf), NaN where unknown."""
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return math.nan


def estimate(particles: int, iterations: int, scenarios: int = 1) -> float:
    """Upper estimate of a job's peak memory [B] (module docstring)."""
    return BASE + particles * (PER_PARTICLE + PER_FLIGHT * scenarios) + particles * iterations * PER_EVALUATION


def limit_bytes(max_memory, physical: float | None = None) -> float:
    """job.max_memory [GiB] in bytes; null: DEFAULT_SHARE x the physical memory (inf where that is unknown)."""
    if max_memory is None:
        phys = physical_memory() if physical is None else physical
        return DEFAULT_SHARE * phys if math.isfinite(phys) else math.inf
    if isinstance(max_memory, bool) or not isinstance(max_memory, (int, float)) or not (
            math.isfinite(max_memory) and max_memory > 0):
        raise MemoryLimitError(f"job.max_memory must be a number > 0 [GiB] or null ({DEFAULT_SHARE:.0%} of the "
                               f"machine's memory), got {max_memory!r}")
    return float(max_memory) * 2**30


def check(particles: int, iterations: int, scenarios: int, max_memory, physical: float | None = None) -> float:
    """The estimate [B]; MemoryLimitError naming the keys when it exceeds the limit."""
    need, limit = estimate(particles, iterations, scenarios), limit_bytes(max_memory, physical)
    if need > limit:
        what = (f"job.max_memory = {max_memory:g} GiB" if max_memory is not None else
                f"job.max_memory (null: {DEFAULT_SHARE:.0%} of this machine's {limit / DEFAULT_SHARE / 2**30:.3g} GiB)")
        raise MemoryLimitError(
            f"the job needs an estimated {need / 2**30:.3g} GiB (budget.particles {particles} x (1 KB + "
            f"{PER_FLIGHT / 1000:g} KB x {scenarios} scenario(s)) + budget.particles x budget.iterations {iterations} "
            f"x {PER_EVALUATION / 1000:g} KB + {BASE / 1e6:.0f} MB), more than {what} = {limit / 2**30:.3g} GiB; "
            "use fewer particles or iterations, or set job.max_memory (GiB) to run it anyway")
    return need
