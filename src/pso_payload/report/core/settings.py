"""The settings of the jobs a report pools: a job's resolved settings as dotted keys, and the check that the jobs
of one table cell differ only in the seed."""

import json
from pathlib import Path

from ...pipeline.jobdir import HYDRA_CONFIG
from .jobs import ReportInputError


def flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = json.dumps(v) if isinstance(v, list) else v
    return out


def settings(directory: Path, summary: dict) -> dict:
    """A job's resolved settings as dotted keys (summary.json ``config``, else .hydra/config.yaml), seed removed."""
    cfg = summary.get("config")
    if not isinstance(cfg, dict):
        from omegaconf import OmegaConf

        try:
            cfg = OmegaConf.to_container(OmegaConf.load(directory / HYDRA_CONFIG), resolve=True)
            cfg = {k: v for k, v in cfg.items() if k not in ("job", "hydra")}
        except Exception:  # noqa: BLE001
            cfg = {"config": "unknown (no config in summary.json or .hydra/config.yaml)"}
    out = flat(cfg)
    out.pop("seed", None)
    return out


def differing(jobs: list, ignore=()) -> dict[str, dict]:
    """key -> {value: [jobs]} for every setting that is not the same in all ``jobs`` (each has dir, summary)."""
    sets = [settings(j.dir, j.summary) for j in jobs]
    out = {}
    for key in sorted(set().union(*sets)):
        if key.startswith(tuple(ignore)):
            continue
        values: dict = {}
        for j, st in zip(jobs, sets):
            values.setdefault(repr(st.get(key, "(absent)")), []).append(j)
        if len(values) > 1:
            out[key] = values
    return out


def check_cells(jobs: list) -> None:
    """ReportInputError if the jobs of one (layout, variant) cell differ in any setting but the seed (each job
    has ``key`` = (layout, variant, seed))."""
    cells: dict[tuple, list] = {}
    for j in jobs:
        cells.setdefault(j.key[:2], []).append(j)
    problems = []
    for (lay, var), js in cells.items():
        for key, values in differing(js).items():
            shown = ", ".join(f"{v} (seed {', '.join(str(j.key[2]) for j in group)})" for v, group in values.items())
            problems.append(f"layout {lay}, variant {var}: {key} = {shown}")
    if problems:
        raise ReportInputError("the jobs of one table cell must share every setting except the seed; these differ:\n  "
                               + "\n  ".join(problems) + "\nrerun the odd jobs with the cell's settings (or move them "
                               "out of the directories), or build separate reports")


def settings_across_cells(jobs: list) -> list[str]:
    """Settings (other than seed, variant.* and layout.*) that differ between table cells, one line each."""
    lines = []
    for key, values in differing(jobs, ignore=("variant.", "layout.")).items():
        cells = {v: sorted({f"{j.key[0]}/{j.key[1]}" for j in group}) for v, group in values.items()}
        lines.append(f"{key}: " + "; ".join(f"{v} ({', '.join(c)})" for v, c in cells.items()))
    return lines
