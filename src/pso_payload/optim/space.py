"""The coordinates an optimiser searches: the gains themselves (``linear``) or their base-10 logarithm (``log``).

An optimiser minimises over a box of *search* coordinates z; the fitness takes *gains* g (gain
units). :class:`SearchSpace` maps between them, per dimension:

* ``linear``: z = g on [lower, upper]; :meth:`SearchSpace.to_gains` and :meth:`SearchSpace.to_search`
  return their input unchanged (no arithmetic, so a run is bitwise a run without the space);
* ``log``: z = log10(g) on [log10 lower, log10 upper] (docs/model.md §13): a uniform draw or a step in z
  is the same relative change of a gain at every size, so a box spanning decades is searched evenly.

:meth:`SearchSpace.wrap` turns a fitness of gains into a fitness of z (the optimisers stay unaware; the
bounded-evaluation protocol of optim/base.py passes through), :meth:`SearchSpace.result_in_gains` turns
an OptimResult's evaluated points back into gains, once, at the boundary that wrapped the fitness.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence, Union

import numpy as np

from .base import Fitness, OptimResult

SPACES = ("log", "linear")

Bound = Union[float, Sequence[float]]


def _per_dim(name: str, value, dims: int) -> tuple[float, ...]:
    """A scalar (every dimension) or a sequence of ``dims`` finite reals -> a tuple of ``dims`` floats."""
    seq = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value] * dims
    if len(seq) != dims:
        raise ValueError(f"{name} must be one number (every gain) or a list of {dims}, got {len(seq)}: {seq}")
    for v in seq:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
            raise ValueError(f"{name} must hold finite real numbers [gain units], got {value!r}")
    return tuple(float(v) for v in seq)


@dataclass(frozen=True)
class SearchSpace:
    """``kind`` (``log`` | ``linear``) over the gain box [lower, upper] (gain units; a scalar for every one of the
    ``dims`` dimensions or one value each). Messages name the config keys' leaves: ``space`` (= kind), ``lower``,
    ``upper``."""

    kind: str = "log"
    lower: Bound = 1e-4  # the default box (docs/model.md §13: where the gains land on layout paper)
    upper: Bound = 10.0
    dims: int = 6

    def __post_init__(self):
        if self.kind not in SPACES:
            raise ValueError(f"space must be one of {SPACES}, got {self.kind!r}")
        if isinstance(self.dims, bool) or not isinstance(self.dims, int) or self.dims < 1:
            raise ValueError(f"dims must be an integer >= 1, got {self.dims!r}")
        lo, hi = _per_dim("lower", self.lower, self.dims), _per_dim("upper", self.upper, self.dims)
        bad = [i for i in range(self.dims) if not lo[i] < hi[i]]
        if bad:
            raise ValueError(f"lower must be < upper in every dimension; violated in dimension(s) {bad}: "
                             f"lower {[lo[i] for i in bad]}, upper {[hi[i] for i in bad]}")
        if self.kind == "log" and min(lo) <= 0:
            raise ValueError(f"lower must be > 0 for space 'log' (log10 of the gain), got {list(lo)}; "
                             "use space 'linear' for a box that includes zero")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @property
    def gain_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower (D,), upper (D,)) in gain units."""
        return np.array(self.lower, dtype=np.float64), np.array(self.upper, dtype=np.float64)

    def box(self) -> np.ndarray:
        """(D, 2) [low, high] in search coordinates: the gain box (linear) or its log10 (log)."""
        b = np.column_stack(self.gain_bounds)
        return np.log10(b) if self.kind == "log" else b

    def to_gains(self, z) -> np.ndarray:
        """Search coordinates (N, D) -> gains (N, D). Log: 10**z; the box's faces map onto the gain box's exactly and
        a point inside stays inside (10**log10(g) may miss g by an ulp); a point outside the box is left outside (the
        fitness refuses it)."""
        z = np.asarray(z, dtype=np.float64)
        if self.kind == "linear":
            return z
        lo, hi = self.gain_bounds
        zb = self.box()
        g = np.power(10.0, z)
        inside = (z >= zb[:, 0]) & (z <= zb[:, 1])
        g = np.where(inside, np.clip(g, lo, hi), g)
        return np.where(z == zb[:, 0], lo, np.where(z == zb[:, 1], hi, g))

    def to_search(self, g) -> np.ndarray:
        """Gains (N, D) -> search coordinates (N, D); log needs g > 0."""
        g = np.asarray(g, dtype=np.float64)
        if self.kind == "linear":
            return g
        if np.any(g <= 0):
            raise ValueError(f"gains must be > 0 in space 'log', got min {np.min(g):g}")
        return np.log10(g)

    def to_unit(self, g) -> np.ndarray:
        """Gains (N, D) -> the unit box [0, 1]^D of the search coordinates, per dimension (each with its own bounds;
        0 = lower, 1 = upper; log: the share of the decades)."""
        zb = self.box()
        return (self.to_search(g) - zb[:, 0]) / (zb[:, 1] - zb[:, 0])

    def from_unit(self, u) -> np.ndarray:
        """The unit box [0, 1]^D -> gains (N, D), the inverse of :meth:`to_unit` (0 and 1 land on the bounds exactly)."""
        u = np.asarray(u, dtype=np.float64)
        zb = self.box()
        z = np.where(u == 0.0, zb[:, 0], np.where(u == 1.0, zb[:, 1], zb[:, 0] + u * (zb[:, 1] - zb[:, 0])))
        return self.to_gains(z)

    def wrap(self, fitness: Fitness) -> "SpaceFitness":
        """``fitness`` of gains as a fitness of search coordinates."""
        return SpaceFitness(self, fitness)

    def result_in_gains(self, result: OptimResult) -> OptimResult:
        """``result`` with its evaluated points (``positions``, ``best_position``) in gains. The per-iteration
        diagnostics stay as the optimiser measured them, in search coordinates (``diversity``: mean distance to the
        centroid over the search box's diagonal; ``mean_abs_velocity``)."""
        if self.kind == "linear":
            return result
        pos = np.asarray(result.positions, dtype=np.float64)
        gains = self.to_gains(pos.reshape(-1, pos.shape[-1])).reshape(pos.shape)
        best = self.to_gains(np.asarray(result.best_position, dtype=np.float64)[None, :])[0]
        return dataclasses.replace(result, positions=gains, best_position=best)


class SpaceFitness:
    """A fitness of gains called with search coordinates; ``accepts_bound`` as the wrapped one (the bound is a
    fitness value, the same in every space)."""

    def __init__(self, space: SearchSpace, fitness: Fitness):
        self.space, self.fitness = space, fitness
        self.accepts_bound = bool(getattr(fitness, "accepts_bound", False))

    def __call__(self, z: np.ndarray, bound: np.ndarray | None = None):
        g = self.space.to_gains(z)
        return self.fitness(g) if bound is None else self.fitness(g, bound=bound)
