"""The best known J per layout (J*) as the end-of-run summary uses it: ``reports/reference/best_known.json``.

Light on purpose (json only, no pandas): the console reads it after every run. A job's gap to J* is
(J - J*) / |J*| of its objective; J* applies only when the reference solved the same problem: the
job's resolved config equals the entry's ``config`` except :data:`SEARCH_KEYS` (the optimiser, its
budget and the seed). The report's own J* (report/core/best_known.py) also counts the report's runs.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

# what a search may change and still solve the same problem (its budget group is ``pso`` in older jobs)
SEARCH_KEYS = ("variant", "budget", "pso", "seed")
FILE = Path("reports") / "reference" / "best_known.json"
REPOSITORY = Path(__file__).resolve().parents[3]  # the checkout this package runs from (editable install)


def problem(config: dict | None) -> dict | None:
    """The resolved config without the search's own keys (None: unknown)."""
    return None if not isinstance(config, dict) else {k: v for k, v in config.items() if k not in SEARCH_KEYS}


@dataclass(frozen=True)
class Reference:
    """J* of one layout: ``J``, and the problem it solved (None: not recorded in the file)."""

    J: float
    config: dict | None

    def gap(self, objective, config: dict | None) -> tuple[float | None, str]:
        """((J - J*) / |J*| or None, '' or why not: another problem / settings not recorded)."""
        if not isinstance(objective, (int, float)) or isinstance(objective, bool) or not math.isfinite(objective):
            return None, "no objective"
        if self.config is not None and problem(config) != self.config:
            return None, "J* is for other settings"
        note = "" if self.config is not None else "settings of J* not recorded"
        return (objective - self.J) / abs(self.J), note


def find(cwd: Path | None = None) -> Path | None:
    """best_known.json under the working directory, else under the checkout this package runs from."""
    for root in (Path.cwd() if cwd is None else Path(cwd), REPOSITORY):
        if (root / FILE).is_file():
            return root / FILE
    return None


def read(path: Path | None) -> dict[str, Reference]:
    """{layout: Reference}; {} for a missing or unreadable file (the summary then shows no gap)."""
    if path is None:
        return {}
    try:
        data = json.loads(Path(path).read_text())
        out = {}
        for lay, e in data["layouts"].items():
            J = float(e["J"])
            if math.isfinite(J) and J != 0:
                out[str(lay)] = Reference(J, problem(e.get("config")))
        return out
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return {}
