"""Planner parameters the optimisers tune beside the paper's six gains (issue 20 item 2, ``planner.tune``;
docs/model.md §16.5).

A gain vector is (6 + m,): the six gains of GAIN_NAMES, then the m parameters of ``planner.tune`` in that
order. The kernels never index it by a magic slot: the leader record carries one column index per tunable
parameter (``tune_cbf_gamma``, ``tune_cbf_margin``; -1 = not tuned, the record's own value is flown), and
the njit readers below return the particle's value or the record's. With ``planner.tune`` empty every index
is -1 and a flight reads exactly what it read before (bitwise).
"""

from __future__ import annotations

from numba import njit

from .gains import GAIN_NAMES

# tunable name -> (the planner option that must be on, default bounds (lower, upper) in its unit, unit)
TUNABLE = {
    "cbf_gamma": ("cbf", (0.05, 50.0), "1/s"),  # CBF rate gamma; upper = leader.CBF_GAMMA_MAX
    "cbf_margin": ("cbf", (0.01, 2.0), "m"),  # CBF margin; 0.01 not 0 so that it can be searched in log10
}


def column_of(tune: tuple, name: str) -> int:
    """The gain-vector column of the tuned parameter ``name`` (6 + its place in ``tune``), -1 if not tuned."""
    return len(GAIN_NAMES) + tune.index(name) if name in tune else -1


def gain_names(tune: tuple = ()) -> tuple[str, ...]:
    """The names of a gain vector's columns: the six gains, then the tuned planner parameters."""
    return GAIN_NAMES + tuple(tune)


@njit(cache=True, error_model="numpy")
def cbf_gamma(gains, lp):
    """The CBF rate gamma [1/s] of this flight: the particle's column if tuned, else ``lp.cbf_gamma``."""
    return gains[lp.tune_cbf_gamma] if lp.tune_cbf_gamma >= 0 else lp.cbf_gamma


@njit(cache=True, error_model="numpy")
def cbf_margin(gains, lp):
    """The CBF margin [m] of this flight: the particle's column if tuned, else ``lp.cbf_margin``."""
    return gains[lp.tune_cbf_margin] if lp.tune_cbf_margin >= 0 else lp.cbf_margin
