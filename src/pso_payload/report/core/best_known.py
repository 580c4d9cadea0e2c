"""The best known J per layout (J*), the optimality gap and the success rate.

J* of a layout is the smaller of the reference optimum (``best_known.json`` as written by
``pipelines/reference.py``: ``{"layouts": {layout: {"J": ...}}}``; a plain ``{layout: J}`` is read too)
and the best J of any run in the report; the report says which, and when a run beat the reference.
A run **succeeds** when its J is within :data:`TOLERANCE` (0.1 %) of J*: ``J <= J* + 0.001 |J*|``;
its **optimality gap** is ``(J - J*) / |J*|``. The J compared is the job's objective (``objective``
in summary.json, the same flight's J for one training scenario; ``J`` for jobs written before it).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ...pipeline.jobdir import SUMMARY
from .jobs import ReportInputError, job_summary
from .settings import flat, settings
from .style import LABEL

TOLERANCE = 1e-3  # success: J within 0.1 % of J*
REFERENCE_FILE = Path("reference") / "best_known.json"  # next to the report: reports/reference/best_known.json
# settings a reference search may change without changing the problem (its optimiser and budget)
FREE_SETTINGS = ("variant.", "budget.", "pso.", "job.")  # pso.: the budget group of older jobs


def read_best_known(path) -> dict[str, dict]:
    """{layout: {"J": float, ...}} from a best-known file (pipelines/reference.py's format or {layout: J})."""
    try:
        data = json.loads(Path(path).read_text())
        layouts = data["layouts"] if isinstance(data, dict) and isinstance(data.get("layouts"), dict) else data
        out = {}
        for lay, v in layouts.items():
            entry = dict(v) if isinstance(v, dict) else {"J": v}
            entry["J"] = float(entry["J"])
            if not math.isfinite(entry["J"]):
                raise ValueError(f"J of layout {lay} is not finite")
            out[str(lay)] = entry
    except (OSError, ValueError, TypeError, KeyError, AttributeError) as exc:
        raise ReportInputError(f"{path}: not a best-known file ({{\"layouts\": {{layout: {{\"J\": ...}}}}}} or "
                               f"{{layout: J}}): {type(exc).__name__}: {exc}") from None
    return out


def default_file(out) -> Path | None:
    """``reports/reference/best_known.json`` next to the report directory ``out``, if it exists."""
    p = Path(out).resolve().parent / REFERENCE_FILE
    return p if p.is_file() else None


def _reference_job(job: str, file) -> Path | None:
    p = Path(job)
    for cand in ([p] if p.is_absolute() else [Path.cwd() / p, Path(file).resolve().parents[2] / p]):
        if (cand / SUMMARY).is_file():
            return cand
    return None


HAND_GIVEN = "settings not recorded in the file (a J* given by hand, not checked)"


def usable(note: str) -> bool:
    """A reference with this settings_check note may be J*: the same problem, or a value given by hand; not one whose
    job solved another problem or cannot be found to check."""
    return not note or note == HAND_GIVEN


def settings_check(entry: dict, file, ours: dict) -> str:
    """'' if the reference job solved the same problem as the report's jobs (``ours``: inputs.settings of one of
    them), else a note: the settings that differ, or why it was not checked. The reference's settings are the
    entry's ``config`` (written into best_known.json with it), else read from its job directory (the entry's
    ``job`` path), so a report on a fresh clone reads the same as where the reference was run."""
    if isinstance(entry.get("config"), dict):
        theirs = flat(entry["config"])
        theirs.pop("seed", None)
    elif not entry.get("job"):
        return HAND_GIVEN
    else:
        d = _reference_job(str(entry["job"]), file) if entry.get("job") and file is not None else None
        if d is None:
            return "settings not checked: the reference job's directory is not available"
        theirs = settings(d, job_summary(d))
    keys = sorted(k for k in set(theirs) | set(ours) if not k.startswith(FREE_SETTINGS)
                  and theirs.get(k, "(absent)") != ours.get(k, "(absent)"))
    if not keys:
        return ""
    return "**computed with other settings**: " + ", ".join(f"{k} = {theirs.get(k, '(absent)')!r} there, "
                                                           f"{ours.get(k, '(absent)')!r} here" for k in keys[:6]) + (
        f" and {len(keys) - 6} more" if len(keys) > 6 else "")


@dataclass(frozen=True)
class BestKnown:
    layout: str
    J_star: float  # min(reference, best run)
    source: str  # "reference" or "runs"
    J_reference: float  # NaN: no reference for this layout
    reference_by: str  # who found the reference ("DE seed 0, 100000 evaluations") or ""
    best_run_J: float
    best_run: str  # "classic PSO seed 3"
    best_run_variant: str
    best_run_seed: int
    settings_note: str = ""  # '' or why the reference may not be the same problem (settings_check)
    best_run_error: float = math.nan  # the best run's J error against dt = 1 ms (J_rel_error; NaN: not known)

    @property
    def beaten(self) -> bool:
        """A run of the report is below the reference (of the same problem)."""
        return math.isfinite(self.J_reference) and self.best_run_J < self.J_reference and usable(self.settings_note)

    def sentence(self, file: str | None) -> str:
        """Where J* comes from, in words."""
        run = f"{self.best_run} (J = {self.best_run_J:.1f})"
        if not math.isfinite(self.J_reference):
            why = f"no reference optimum for this layout in `{file}`" if file else "no reference optimum given"
            return f"J* = {self.J_star:.1f} m s^2 is the best J of any run in this report, {run} ({why})"
        ref = f"the reference optimum in `{file}`" + (f" ({self.reference_by})" if self.reference_by else "")
        if not usable(self.settings_note):
            return (f"J* = {self.J_star:.1f} m s^2 is the best J of any run in this report, {run}; {ref} "
                    f"(J = {self.J_reference:.1f}) is not used, it may be another problem [{self.settings_note}]")
        if self.settings_note:
            ref += f" [{self.settings_note}]"
        if self.beaten:
            lead = (self.J_reference - self.best_run_J) / abs(self.J_reference)
            text = (f"J* = {self.J_star:.1f} m s^2: {run} **beat** {ref} (J = {self.J_reference:.1f}) by "
                    f"{100 * lead:.3g} %, so J* is that run's J")
            if math.isfinite(self.best_run_error) and self.best_run_error > lead:
                text += (f"; the lead is smaller than that run's own J error against dt = 1 ms "
                         f"({100 * self.best_run_error:.3g} %), so it is within numerical error, not a better optimum")
            return text
        return (f"J* = {self.J_star:.1f} m s^2 is {ref}; the best run in this report, {run}, is "
                f"{100 * (self.best_run_J - self.J_star) / abs(self.J_star):.3g} % above it")


def _by(entry: dict) -> str:
    parts = [LABEL.get(str(entry.get("variant")), str(entry.get("variant"))) if entry.get("variant") else "",
             f"seed {entry['seed']}" if entry.get("seed") is not None else "",
             f"{entry['evaluations']} evaluations" if entry.get("evaluations") else ""]
    return ", ".join(p for p in parts if p)


def best_known(df: pd.DataFrame, reference: dict[str, dict] | None, file=None,
               ours: dict[str, dict] | None = None) -> dict[str, BestKnown]:
    """J* per layout of ``df`` (one row per job, columns layout, variant, seed, objective). With ``file`` (the
    reference file) and ``ours`` (layout -> inputs.settings of one report job) each reference is checked against
    the report's settings (settings_check)."""
    out = {}
    for lay, g in df.groupby("layout", sort=False):
        best = g.sort_values(["objective", "variant", "seed"]).iloc[0]
        ref = (reference or {}).get(lay)
        J_ref = float(ref["J"]) if ref else math.nan
        run_J = float(best["objective"])
        note = settings_check(ref, file, ours[lay]) if ref and ours and lay in ours else ""
        # a reference of another (or an unverifiable) problem is not this report's J*: the best run is
        use_ref = math.isfinite(J_ref) and J_ref <= run_J and usable(note)
        err = pd.to_numeric(best.get("J_rel_error", math.nan), errors="coerce")  # NaN: not known
        out[lay] = BestKnown(lay, J_ref if use_ref else run_J, "reference" if use_ref else "runs", J_ref,
                             _by(ref) if ref else "", run_J,
                             f"{LABEL.get(best['variant'], best['variant'])} seed {int(best['seed'])}",
                             str(best["variant"]), int(best["seed"]), note, float(err))
    return out


def gap(J, j_star: float) -> np.ndarray:
    """Optimality gap (J - J*) / |J*|."""
    return (np.asarray(J, dtype=np.float64) - j_star) / abs(j_star)


def success(J, j_star: float, tolerance: float = TOLERANCE) -> np.ndarray:
    """J within ``tolerance`` of J* (the comparison the success rate counts)."""
    return np.asarray(J, dtype=np.float64) <= j_star + tolerance * abs(j_star)


def success_curve(curves: np.ndarray, j_star: float, tolerance: float = TOLERANCE) -> np.ndarray:
    """Share of runs (rows of ``curves``: global best per iteration) within ``tolerance`` of J* at each iteration."""
    return success(curves, j_star, tolerance).mean(axis=0)
