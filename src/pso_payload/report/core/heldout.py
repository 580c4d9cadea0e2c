"""What the generalisation and planners reports read the same way from a held-out evaluation: the status a
flight is counted with, how its re-flights at dt = 1 ms change it (issue 19.5), and which code flew it.

``python -m pso_payload.evaluate`` flies every held-out flight at the job's dt (``status``), again at 1 ms
(``status_fine_step``: the counted status) and again with only the plant at 1 ms, the controllers at the job's
dt (``status_fine_plant``: not counted; it splits a change of status into the integration's share and the
controllers' sampling, docs/model.md §10). Older evaluations lack the re-flights (no column, or empty / missing
values): there ``status`` is counted. evaluation.json names the commit whose code flew the evaluation
(``evaluation_commit``); older ones do not.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .tables import pct

FINE_STATUS = "status_fine_step"  # the status at dt = 1 ms (evaluations that re-fly it); else ``status``
PLANT_STATUS = "status_fine_plant"  # the status with only the plant at 1 ms (evaluations that re-fly it; not counted)
NOT_RECORDED = "not recorded"  # an evaluation.json written before it named the code that flew it


def flown_by(evaluation: dict) -> str:
    """The commit whose code flew a held-out evaluation (its evaluation.json), or NOT_RECORDED."""
    return str(evaluation.get("evaluation_commit") or NOT_RECORDED)


def recorded(col: pd.Series) -> np.ndarray:
    """Which rows of a re-flight's status column hold a status (older evaluations leave it missing or empty)."""
    return col.notna().to_numpy() & (col.astype(str).str.len() > 0).to_numpy()


def status_used(flights: pd.DataFrame) -> np.ndarray:
    """The status each flight is counted with: ``status_fine_step`` where present and set, else ``status``."""
    status = flights["status"].astype(str).to_numpy(object)
    if FINE_STATUS not in flights.columns:
        return status
    fine = flights[FINE_STATUS]
    return np.where(recorded(fine), fine.astype(str).to_numpy(object), status)


def change_line(flights: pd.DataFrame) -> list[str]:
    """How many held-out flights end with another status at dt = 1 ms than at 10 ms, and how many of those also
    with only the plant at 1 ms (the integration's share; the rest is the controllers' sampling, docs/model.md §10);
    no line when no flight was re-flown at 1 ms."""
    if FINE_STATUS not in flights or not recorded(flights[FINE_STATUS]).any():
        return []
    fine = recorded(flights[FINE_STATUS])
    status = flights["status"].astype(str).to_numpy()
    changed = fine & (flights[FINE_STATUS].astype(str).to_numpy() != status)
    n, c = int(fine.sum()), int(changed.sum())
    line = (f"Of the {n:,} held-out flights flown again at dt = 1 ms, {c:,} ({pct(c / n, 2)}) end with another "
            "status there than at the jobs' dt (the rates count the 1 ms status)")
    plant = recorded(flights[PLANT_STATUS]) if PLANT_STATUS in flights else np.zeros(len(flights), bool)
    if not plant.any():
        return [line + "; with only the plant at 1 ms: not recorded by these evaluations."]
    p_changed = plant & (flights[PLANT_STATUS].astype(str).to_numpy() != status)
    both = int((changed & p_changed).sum())
    known = int((changed & plant).sum())
    return [line + f"; with only the plant at 1 ms (the controllers at the jobs' dt) {int(p_changed.sum()):,} of the "
            f"{int(plant.sum()):,} flights that recorded it do, {both:,} of the {known:,} changed ones among them: the "
            f"other {known - both:,} change with the controllers' sampling, not with the integration."]
