"""atomic.fetch_add: the counter the lane kernel's threads take their flights from (kernel_lanes.py)."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba import njit, prange

from pso_payload.sim.atomic import fetch_add


@njit
def _take_all(counter, n, seen):
    taken = 0
    while True:
        k = fetch_add(counter, 0, 1)
        if k >= n:
            return taken
        seen[k] += 1
        taken += 1


@njit(parallel=True)
def _take_in_parallel(counter, n, workers):
    seen = np.zeros(n, dtype=np.int64)
    taken = np.zeros(workers, dtype=np.int64)
    for w in prange(workers):
        taken[w] = _take_all(counter, n, seen)
    return seen, taken


@njit
def _adds(counter):
    a = fetch_add(counter, 1, 5)
    b = fetch_add(counter, 1, -2)
    return a, b


def test_fetch_add_returns_the_value_before_the_addition():
    c = np.array([7, 10], dtype=np.int64)
    assert _adds(c) == (10, 15) and c.tolist() == [7, 13]


@pytest.mark.parametrize("workers", sorted({1, 2, numba.config.NUMBA_NUM_THREADS, 5}))
def test_every_index_is_handed_out_exactly_once_across_threads(workers):
    n = 200_000
    counter = np.zeros(1, dtype=np.int64)
    seen, taken = _take_in_parallel(counter, n, workers)
    assert seen.min() == 1 and seen.max() == 1  # none twice (a lost update), none skipped
    assert taken.sum() == n and counter[0] == n + workers  # each worker's last try finds none left


def test_fetch_add_refuses_what_is_not_an_int64_counter():
    with pytest.raises(numba.core.errors.TypingError):
        _adds(np.zeros(2, dtype=np.float64))
