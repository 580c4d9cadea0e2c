"""Simulation stage: plant (§II), obstacles and layouts, IAPF leader (§III.A.1), sliding-mode and
PID control (§III.B-C), the batched closed-loop kernel and fitness (§IV), hover stability.

Numba's on-disk cache of the kernels is set up here, before any kernel is decorated
(:mod:`.jit_cache`): keyed on the kernels' whole source closure and toolchain, in a directory
checked writable (never next to the sources), every entry checked against its checksum before
numba may load it.
"""

from __future__ import annotations

from . import jit_cache

jit_cache.configure()
