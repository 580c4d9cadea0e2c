"""The job finder of every report: the jobs under sweep directories as ``pipeline.jobdir.iter_jobs`` finds them,
sorted into used jobs and the not-used list with one policy, and the readers of their files.

A job is used only if jobdir calls it complete (its summary says complete, its manifest matches every file,
the summary agrees with convergence.parquet). Everything else is **not used**, listed with its kind and the
reason, never dropped silently:

* ``missing``: a job directory without summary.json (killed, or still running), or a job a sweep's
  ``multirun.yaml`` asked for that has no directory;
* ``corrupt``: jobdir's ``damaged`` (an unreadable summary.json, files that do not match the manifest: every
  bad file named);
* ``failed``: the job ran and failed (its summary, or its line in the sweep's ``failed_jobs.jsonl``);
* ``incomplete outputs``: a summary but no manifest;
* ``duplicate``: the same job twice (a study's key): the newest is used.

Reports read a summary as a dict (:func:`summary_dict`: summary.json's keys as ``JobSummary`` names them).
"""

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from ...pipeline.jobdir import (
    COMPLETE, CONVERGENCE, DAMAGED, FAILED, HYDRA_CONFIG, OBSTACLES, SUMMARY, TMP_PREFIX, TRAJECTORY, JobSummary,
    iter_jobs, read_summary,
)

NEEDED = {  # columns a report reads from each job file
    CONVERGENCE: ("iteration", "gbest"),
    TRAJECTORY: ("t_s", "quad_x_m", "quad_y_m", "payload_x_m", "payload_y_m",
                 *(f"{w}_err_{a}_m" for w in ("payload", "quad") for a in "xyz")),
    OBSTACLES: ("kind", "cx_m", "cy_m", "hx_m", "hy_m", "r_m", "vx_m_s", "vy_m_s", "moving"),
}


class ReportInputError(RuntimeError):
    """A job file is unreadable or malformed; the message names the file."""


@dataclass(frozen=True)
class NotUsed:
    """A job that is not used: its kind (module docstring), directory, what is known of it, and why."""

    kind: str
    dir: Path
    summary: dict  # its summary.json, else layout/variant/seed from .hydra/config.yaml (or nothing)
    reason: str

    def row(self, columns, **keys) -> dict:
        """The not-used table row: ``kind``, ``path``, ``reason`` and summary values (``keys``: column -> summary
        key where they differ). A table without a ``kind`` column gets the kind in the reason (a failed job's
        reason is its error)."""
        reason = self.reason if "kind" in columns or self.kind == "failed" else f"{self.kind}: {self.reason}"
        known = {"kind": self.kind, "path": rel_path(self.dir), "reason": reason}
        return {c: known[c] if c in known else self.summary.get(keys.get(c, c)) for c in columns}


@dataclass
class Scan:
    """What :func:`scan` found: complete, intact jobs (directory, summary) and the not-used ones."""

    jobs: list[tuple[Path, dict]] = field(default_factory=list)
    not_used: list[NotUsed] = field(default_factory=list)


def rel_path(p: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def seed_of(v) -> int:
    """A summary's seed as an integer (-1 if it has none)."""
    try:
        return int(v)
    except (TypeError, ValueError):
        return -1


def summary_dict(s: JobSummary) -> dict:
    """A job's summary as the reports read it (``JobSummary.to_dict``); ``objective`` of a job written before it
    existed is its J (the same flight's J for one training scenario)."""
    d = s.to_dict()
    if d.get("objective") is None:
        d["objective"] = d.get("J")
    return d


def job_summary(directory: Path) -> dict:
    """The :func:`summary_dict` of the job in ``directory``; ReportInputError if it is unreadable."""
    try:
        return summary_dict(read_summary(directory))
    except (OSError, ValueError) as exc:
        raise ReportInputError(f"{directory / SUMMARY}: unreadable summary ({type(exc).__name__}: {exc})") from None


def read_parquet(path: Path, columns=None) -> pd.DataFrame:
    need = NEEDED.get(path.name, ())
    try:
        df = pq.read_table(path).to_pandas()
    except Exception as exc:  # noqa: BLE001 (pyarrow raises several types for damaged files)
        raise ReportInputError(f"{path}: unreadable Parquet ({type(exc).__name__}: {exc})") from None
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise ReportInputError(f"{path}: missing columns {missing}")
    return df[list(columns)] if columns is not None else df


def skipped(p: Path) -> bool:
    return any(part.startswith(TMP_PREFIX) for part in p.parts)


def hydra_key(d: Path) -> dict:
    """layout, variant, seed of a job directory without summary, from the config it was launched with."""
    from omegaconf import OmegaConf

    try:
        cfg = OmegaConf.load(d / HYDRA_CONFIG)
        return {"layout": OmegaConf.select(cfg, "layout.name"), "variant": OmegaConf.select(cfg, "variant.name"),
                "seed": OmegaConf.select(cfg, "seed")}
    except Exception:  # noqa: BLE001 (no or unreadable config: the key stays unknown)
        return {}


def expected_grid(multirun_yaml: Path) -> set[tuple[str, str, int]]:
    """(layout, variant, seed) combinations a Hydra sweep asked for, from its multirun.yaml."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    try:
        cfg = OmegaConf.load(multirun_yaml)
        params = dict(OmegaConf.select(cfg, "hydra.sweeper.params") or {})
        task = list(OmegaConf.select(cfg, "hydra.overrides.task") or [])
        values = {"layout": [str(OmegaConf.select(cfg, "layout.name"))],
                  "variant": [str(OmegaConf.select(cfg, "variant.name"))], "seed": [str(cfg.get("seed", 0))]}
        parser = OverridesParser.create()
        for o in parser.parse_overrides([f"{k}={v}" for k, v in params.items()] + task):
            if o.key_or_group in values:  # later (command line) wins, as in Hydra's sweeper
                values[o.key_or_group] = (list(o.sweep_string_iterator()) if o.is_sweep_override()
                                          else [o.get_value_element_as_str()])
    except Exception as exc:  # noqa: BLE001
        raise ReportInputError(f"{multirun_yaml}: cannot read the sweep definition ({exc})") from None
    return {(lay, var, int(seed)) for lay, var, seed in itertools.product(values["layout"], values["variant"],
                                                                            values["seed"])}


def missing_from_sweeps(roots, known: dict[Path, dict]) -> list[NotUsed]:
    """A ``missing`` entry for every (layout, variant, seed) a sweep's multirun.yaml under ``roots`` asked for
    without a job directory under it; ``known``: what each job directory found is (its summary or key)."""
    out = []
    for mr in [p for root in map(Path, roots) for p in root.rglob("multirun.yaml") if not skipped(p)]:
        here = mr.parent.resolve()
        seen = {(str(s.get("layout")), str(s.get("variant")), seed_of(s.get("seed")))
                for d, s in known.items() if here in d.parents}
        for lay, var, seed in sorted(expected_grid(mr) - seen):
            out.append(NotUsed("missing", here, {"layout": lay, "variant": var, "seed": seed},
                               "in the sweep definition (multirun.yaml) but no job directory"))
    return out


def scan(roots) -> Scan:
    """Sort every job under ``roots`` into used and not used (module docstring; duplicates: :func:`newest`).
    ReportInputError if a root does not exist or there is no job at all."""
    roots = [Path(r) for r in roots]
    try:
        records = list(iter_jobs(roots))
    except FileNotFoundError as exc:
        raise ReportInputError(str(exc)) from None
    if not records:
        raise ReportInputError(f"no job (summary.json or .hydra/) under {', '.join(map(str, roots))}")
    out = Scan()
    for rec in records:
        s = summary_dict(rec.summary) if rec.summary is not None else hydra_key(rec.dir)
        if rec.state == COMPLETE:
            out.jobs.append((rec.dir, s))
        else:
            kind = {FAILED: "failed", DAMAGED: "corrupt"}.get(rec.state, "incomplete outputs" if rec.summary
                                                                   else "missing")
            out.not_used.append(NotUsed(kind, rec.dir, s, rec.reason))
    known = {n.dir: n.summary for n in out.not_used} | dict(out.jobs)
    out.not_used += missing_from_sweeps(roots, known)
    return out


def newest(jobs: list, key, what: str) -> tuple[dict, list[NotUsed]]:
    """{key(job): job} keeping the newest summary.json of each key; the others as ``duplicate`` (``what``: the
    key in words). A job has ``dir`` and ``summary``."""
    best: dict = {}
    dropped = []
    for job in jobs:
        k = key(job)
        old = best.get(k)
        if old is not None:
            keep, drop = sorted([old, job], key=lambda j: ((j.dir / SUMMARY).stat().st_mtime, str(j.dir)))[::-1]
            dropped.append(NotUsed("duplicate", drop.dir, drop.summary,
                                   f"same {what} as {rel_path(keep.dir)} (newer, used)"))
            job = keep
        best[k] = job
    return best, dropped
