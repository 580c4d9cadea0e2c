"""Named records the numba kernels read, generated from the parameter dataclasses.

The kernels never index packed parameter arrays by position: they read ``veh.link_lengths[i]``,
``sim.settle_radius``, ``pos.lam[0]``. Each record is a numpy structured scalar (numba types it
as a ``Record`` with named, typed fields; structured arrays, unlike tuples holding arrays, also
pass into ``prange`` loops). :func:`kernel_params` nests the six of them into one record
(``p.vehicle``, ``p.position``, ``p.attitude``, ``p.leader``, ``p.sim``, ``p.cost``).

One declaration per parameter: a dataclass field the kernels read is declared with
:func:`kernel_field` (its numpy type and shape, optionally a record name and a conversion), and
the record's dtype is generated from those fields (:func:`dtype_of`). Quantities derived from
several fields (total mass, cable length, thrust limit, the recording stride) are properties of
their dataclass, listed in its ``KERNEL_DERIVED`` as (property, numpy type): computed in one place,
the property, for Python and kernels alike.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Callable, ClassVar, NamedTuple

import numpy as np

F8, I8, B1 = np.float64, np.int64, np.bool_
PER_LINK = "n"  # the shape of a field with one entry per cable link
_KEY = "kernel"


class KernelField(NamedTuple):
    """How a dataclass field reaches the kernels: numpy type, shape ((), (3,) or PER_LINK), record name,
    and a conversion of the value (e.g. a choice string to its code), None = as it is."""

    kind: type
    shape: tuple | str
    name: str | None
    convert: Callable | None


def kernel_field(default, kind=F8, shape=(), *, name: str | None = None, convert: Callable | None = None):
    """A dataclass field (``default``) that is also a field of the class's kernel record."""
    return dataclasses.field(default=default, metadata={_KEY: KernelField(kind, shape, name, convert)})


def choice_code(choices: tuple) -> Callable:
    """Conversion of a choice string to its index in ``choices`` (the kernel's code)."""
    return choices.index


class KernelRecord:
    """Base of a parameter dataclass with a kernel record: fields from :func:`kernel_field`, derived
    quantities from ``KERNEL_DERIVED``."""

    KERNEL_DERIVED: ClassVar[tuple] = ()  # (property name, numpy type), appended after the fields

    def record(self) -> np.void:
        """The named record the numba kernels read (:func:`dtype_of`)."""
        rec = np.zeros((), dtype=dtype_of(self))
        for name, value in record_values(self):
            rec[name] = value
        return rec[()]


@functools.lru_cache(maxsize=None)
def _spec(cls: type) -> tuple:
    """(attribute, record name, numpy type, shape, conversion) of every kernel field of ``cls``, then its derived ones."""
    out = []
    for f in dataclasses.fields(cls):
        k = f.metadata.get(_KEY)
        if k is not None:
            out.append((f.name, k.name or f.name, k.kind, k.shape, k.convert))
    out += [(name, name, kind, (), None) for name, kind in cls.KERNEL_DERIVED]
    return tuple(out)


def dtype_of(obj) -> np.dtype:
    """The record dtype of the parameter dataclass instance ``obj`` (PER_LINK fields take its value's length)."""
    return np.dtype([(rec, kind, (len(getattr(obj, attr)),) if shape == PER_LINK else shape)
                     for attr, rec, kind, shape, _ in _spec(type(obj))], align=True)


def record_values(obj) -> list[tuple[str, object]]:
    """(record name, value) of every field of ``obj``'s record."""
    return [(rec, getattr(obj, attr) if convert is None else convert(getattr(obj, attr)))
            for attr, rec, _, _, convert in _spec(type(obj))]


def kernel_params(vehicle, control, planner, sim, cost, substeps: int = 1) -> np.ndarray:
    """(1,) array of the nested record of everything a flight reads besides the gains and the scenario
    (kernels read element 0); ``substeps``: the plant's RK4 steps per control step of sim.dt (``p.substeps``)."""
    parts = {"vehicle": vehicle, "position": control.position, "attitude": control.attitude, "leader": planner,
             "sim": sim, "cost": cost}
    out = np.zeros(1, dtype=np.dtype([*((name, dtype_of(obj)) for name, obj in parts.items()), ("substeps", I8)],
                                     align=True))
    for name, obj in parts.items():
        out[0][name] = obj.record()
    out[0]["substeps"] = substeps
    return out
