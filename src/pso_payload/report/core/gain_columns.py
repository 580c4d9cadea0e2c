"""Which gains a job's gain vector has, for the reports (issue 20 item 2): the six of the paper, then the planner
parameters it tuned (summary.json ``gain_names``; a job written before that field: the six)."""

from __future__ import annotations

import json

from ...sim.gains import GAIN_NAMES
from ...sim.tuned import TUNABLE


def names_of(row) -> tuple[str, ...]:
    """The gain names of one job (a summary dict, a jobs-frame row or a JobSummary); the six without ``gain_names``."""
    get = row.get if hasattr(row, "get") else (lambda k, d=None: getattr(row, k, d))
    v = get("gain_names", None)
    if isinstance(v, str):  # JSON text (runs table)
        v = json.loads(v)
    return tuple(v) if isinstance(v, (list, tuple)) and len(v) else GAIN_NAMES


def columns_of(df) -> tuple[str, ...]:
    """The gain columns of a jobs frame: the six, then every tuned planner parameter some job has (TUNABLE order)."""
    return GAIN_NAMES + tuple(n for n in TUNABLE if n in getattr(df, "columns", ()))


def tuned_of(names) -> tuple[str, ...]:
    """The tuned planner parameters among ``names`` (what follows the six gains)."""
    return tuple(names)[len(GAIN_NAMES):]
