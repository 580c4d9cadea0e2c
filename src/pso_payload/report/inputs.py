"""Report stage, inputs: find the jobs under sweep directories and read their files.

Only what the jobs wrote is read (``summary.json``, ``manifest.json`` and Parquet, see
``tracking.py``). A job is used only if its manifest matches every file (pipeline/manifest.py);
a damaged, unreadable or incomplete job is listed in ``not_used`` with every bad file named, never
used and never dropped silently. The jobs of one table cell (layout x variant) must share every
resolved setting except the seed (summary.json ``config``), else :class:`ReportInputError` names
the keys that differ.
"""

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from ..optim.registry import REGISTRY
from ..pipeline import manifest
from ..pipeline.runs import recorded_failures
from ..pipeline.tracking import MANIFEST
from ..optim.registry import VARIANTS as ORDER  # report order = the optimisers' order
from ..pipeline.tracking import CONVERGENCE, OBSTACLES, SUMMARY, TRAJECTORY  # noqa: F401  (the file names jobs write)
from ..pipeline.tracking import GAIN_COLUMNS as GAINS  # noqa: F401  (used by the other report modules)

LABEL = {name: e.label for name, e in REGISTRY.items()}
COLOR = {"classic": "tab:blue", "tviw": "tab:orange", "sapso": "tab:green", "de": "tab:gray", "cmaes": "tab:red",
         "random": "tab:brown", "lhs": "tab:purple", "ngopt": "tab:olive"}
# the paper's variants solid, the baselines (not in the paper) dashed, in every figure
LINESTYLE = {name: "-" if e.in_paper else "--" for name, e in REGISTRY.items()}
IN_PAPER = tuple(name for name, e in REGISTRY.items() if e.in_paper)
# §IV of the paper; its "k_m = diag([0.0649, 0646, 065])" for SAPSO is read as 0.0646, 0.065.
PAPER_GAINS = {
    "sapso": (0.0649, 0.0646, 0.065, 0.0122, 0.0121, 0.0123),
    "tviw": (0.0656, 0.0654, 0.0653, 0.0146, 0.0146, 0.014),
    "classic": (0.0622, 0.0625, 0.0624, 0.0086, 0.0085, 0.0086),
}
GRAZE_M = 0.05  # a final flight closer than this to an obstacle "grazes" it (README text)
SETTLE_BAND_M = 0.25  # per-axis settling: last time |e_axis| > this (the simulator's settling band)
NEEDED = {
    CONVERGENCE: ("iteration", "gbest"),
    TRAJECTORY: ("t_s", "quad_x_m", "quad_y_m", "payload_x_m", "payload_y_m",
                 *(f"{w}_err_{a}_m" for w in ("payload", "quad") for a in "xyz")),
    OBSTACLES: ("kind", "cx_m", "cy_m", "hx_m", "hy_m", "r_m", "vx_m_s", "vy_m_s", "moving"),
}


OPTIONAL_TRAJECTORY = ("quad_z_m", "payload_z_m", "clearance_m")


class ReportInputError(RuntimeError):
    """A job file is unreadable or malformed; the message names the file."""


# --------------------------------------------------------------------------- inputs


@dataclass
class Job:
    dir: Path
    summary: dict
    convergence: pd.DataFrame | None = None
    trajectory: pd.DataFrame | None = None
    obstacles: pd.DataFrame | None = None

    @property
    def key(self) -> tuple[str, str, int]:
        s = self.summary
        return (str(s.get("layout")), str(s.get("variant")), _int(s.get("seed")))


@dataclass
class Inputs:
    roots: list[Path]
    jobs: list[Job] = field(default_factory=list)  # complete, all outputs present, used
    not_used: list[dict] = field(default_factory=list)  # kind, layout, variant, seed, path, reason


def _int(v):
    try:
        return int(v)
    except (TypeError, ValueError):
        return -1


def read_summary(path: Path) -> dict:
    try:
        s = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReportInputError(f"{path}: unreadable summary ({type(exc).__name__}: {exc})") from None
    if not isinstance(s, dict) or not {"variant", "seed", "layout", "complete"} <= s.keys():
        raise ReportInputError(f"{path}: not a job summary (needs variant, seed, layout, complete)")
    return s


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


def _skip(p: Path) -> bool:
    return any(part.startswith(".tmp-") for part in p.parts)


def _hydra_key(d: Path) -> dict:
    """layout, variant, seed of a job directory without summary, from the config it was launched with."""
    from omegaconf import OmegaConf

    try:
        cfg = OmegaConf.load(d / ".hydra" / "config.yaml")
        return {"layout": OmegaConf.select(cfg, "layout.name"), "variant": OmegaConf.select(cfg, "variant.name"),
                "seed": OmegaConf.select(cfg, "seed")}
    except Exception:  # noqa: BLE001 (no or unreadable config: the key stays unknown)
        return {}


def _summary_or_problem(p: Path) -> tuple[dict | None, str | None]:
    try:
        return read_summary(p), None
    except ReportInputError as exc:
        return None, str(exc)


def discover(roots) -> Inputs:
    """Find every job under ``roots``; sort them into used jobs and the not-used list (no Parquet read yet)."""
    roots = [Path(r) for r in roots]
    inp = Inputs(roots=roots)
    found: dict[Path, dict | None] = {}
    bad: dict[Path, str] = {}
    sweeps: list[Path] = []
    for root in roots:
        if not root.is_dir():
            raise ReportInputError(f"{root}: no such directory")
        for p in root.rglob(SUMMARY):
            if not _skip(p):
                found[p.parent.resolve()], problem = _summary_or_problem(p)
                if problem:
                    bad[p.parent.resolve()] = problem
        for p in root.rglob(".hydra"):
            if p.is_dir() and not _skip(p) and p.parent.resolve() not in found:
                found[p.parent.resolve()] = None
        sweeps += [p for p in root.rglob("multirun.yaml") if not _skip(p)]
    failures = [(d, s) for _, d, s in recorded_failures(roots) if d not in found]
    if not found and not failures:
        raise ReportInputError(f"no job (summary.json or .hydra/) under {', '.join(map(str, roots))}")

    def note(kind, d, s, reason):
        s = s or {}
        inp.not_used.append({"kind": kind, "layout": s.get("layout"), "variant": s.get("variant"),
                             "seed": s.get("seed"), "path": rel_path(d), "reason": reason})

    keys: dict[Path, dict] = {}  # what each directory is (for the sweep-definition check)
    best: dict[tuple, Job] = {}
    for d, s in sorted(found.items()):
        if d in bad:
            keys[d] = _hydra_key(d)
            note("corrupt", d, keys[d], bad[d])
            continue
        if s is None:
            keys[d] = _hydra_key(d)
            note("missing", d, keys[d], "job directory without summary.json (killed, or still running)")
            continue
        keys[d] = s
        if s.get("complete") is not True:
            note("failed", d, s, str(s.get("error") or f"status {s.get('status')}, complete = false"))
        elif problems := manifest.check(d, (SUMMARY, *NEEDED)):
            kind = "corrupt" if (d / MANIFEST).exists() else "incomplete outputs"
            note(kind, d, s, "; ".join(problems))
        else:
            job = Job(d, s)
            old = best.get(job.key)
            if old is not None:
                keep, drop = sorted([old, job], key=lambda j: (j.dir / SUMMARY).stat().st_mtime)[::-1]
                note("duplicate", drop.dir, drop.summary,
                     f"same layout, variant and seed as {rel_path(keep.dir)} (newer, used)")
                job = keep
            best[job.key] = job
    for d, s in failures:
        keys[d] = s
        note("failed", d, s, f"{s.get('error')} (recorded in the sweep's failed_jobs.jsonl)")
    inp.jobs = [best[k] for k in sorted(best, key=_sort_key)]

    for mr in sweeps:
        here = mr.parent.resolve()
        seen = {(str(s.get("layout")), str(s.get("variant")), _int(s.get("seed")))
                for d, s in keys.items() if here in d.parents}
        for lay, var, seed in sorted(expected_grid(mr) - seen):
            inp.not_used.append({"kind": "missing", "layout": lay, "variant": var, "seed": seed, "path": rel_path(here),
                                 "reason": "in the sweep definition (multirun.yaml) but no job directory"})
    check_cells(inp.jobs)
    return inp


def load(inp: Inputs) -> Inputs:
    """Read the Parquet files of every used job; a job with an unreadable file moves to ``not_used``."""
    used = []
    for job in inp.jobs:
        problems = []
        for name in (CONVERGENCE, TRAJECTORY, OBSTACLES):
            try:
                df = read_parquet(job.dir / name)
            except ReportInputError as exc:
                problems.append(str(exc))
                continue
            if name == CONVERGENCE:
                job.convergence = df[["iteration", "gbest"]]
            elif name == TRAJECTORY:  # plus what Fig. 4's closest approach uses, where the job recorded it
                job.trajectory = df[list(NEEDED[TRAJECTORY]) + [c for c in df.columns if c in OPTIONAL_TRAJECTORY
                                                                 or (c.startswith("link") and c.endswith("_m"))]]
            else:
                job.obstacles = df
        if problems:
            s = job.summary
            inp.not_used.append({"kind": "corrupt", "layout": s.get("layout"), "variant": s.get("variant"),
                                 "seed": s.get("seed"), "path": rel_path(job.dir), "reason": "; ".join(problems)})
        else:
            used.append(job)
    inp.jobs = used
    return inp


# --------------------------------------------------------------------------- settings of the pooled jobs


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = json.dumps(v) if isinstance(v, list) else v
    return out


def settings(job: Job) -> dict:
    """The job's resolved settings as dotted keys (summary.json ``config``, else .hydra/config.yaml), seed removed."""
    cfg = job.summary.get("config")
    if not isinstance(cfg, dict):
        from omegaconf import OmegaConf

        try:
            cfg = OmegaConf.to_container(OmegaConf.load(job.dir / ".hydra" / "config.yaml"), resolve=True)
            cfg = {k: v for k, v in cfg.items() if k not in ("job", "hydra")}
        except Exception:  # noqa: BLE001
            cfg = {"config": "unknown (no config in summary.json or .hydra/config.yaml)"}
    flat = _flat(cfg)
    flat.pop("seed", None)
    return flat


def _differing(jobs: list[Job], ignore=()) -> dict[str, dict]:
    """key -> {value: [jobs]} for every setting that is not the same in all ``jobs``."""
    sets = [settings(j) for j in jobs]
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


def check_cells(jobs: list[Job]) -> None:
    """ReportInputError if the jobs of one (layout, variant) cell differ in any setting but the seed."""
    cells: dict[tuple, list[Job]] = {}
    for j in jobs:
        cells.setdefault(j.key[:2], []).append(j)
    problems = []
    for (lay, var), js in cells.items():
        for key, values in _differing(js).items():
            shown = ", ".join(f"{v} (seed {', '.join(str(j.key[2]) for j in group)})" for v, group in values.items())
            problems.append(f"layout {lay}, variant {var}: {key} = {shown}")
    if problems:
        raise ReportInputError("the jobs of one table cell must share every setting except the seed; these differ:\n  "
                               + "\n  ".join(problems) + "\nrerun the odd jobs with the cell's settings (or move them "
                               "out of the directories), or build separate reports")


def settings_across_cells(jobs: list[Job]) -> list[str]:
    """Settings (other than seed, variant.* and layout.*) that differ between table cells, one line each."""
    lines = []
    for key, values in _differing(jobs, ignore=("variant.", "layout.")).items():
        cells = {v: sorted({f"{j.key[0]}/{j.key[1]}" for j in group}) for v, group in values.items()}
        lines.append(f"{key}: " + "; ".join(f"{v} ({', '.join(c)})" for v, c in cells.items()))
    return lines


def not_used_frame(inp: Inputs) -> pd.DataFrame:
    """The not-used list as a table; seeds as integers (missing ones empty)."""
    nu = pd.DataFrame(inp.not_used, columns=["kind", "layout", "variant", "seed", "path", "reason"])
    seeds = pd.to_numeric(nu["seed"], errors="coerce")
    nu["seed"] = pd.Series([int(x) if pd.notna(x) else None for x in seeds], index=nu.index, dtype=object)
    return nu


def rel_path(p: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def _sort_key(key):
    lay, var, seed = key
    return (lay != "paper", lay, ORDER.index(var) if var in ORDER else len(ORDER), var, seed)


def variants_of(df: pd.DataFrame) -> list[str]:
    present = set(df["variant"])
    return [v for v in ORDER if v in present] + sorted(present - set(ORDER))


def layouts_of(df: pd.DataFrame) -> list[str]:
    present = set(df["layout"])
    return (["paper"] if "paper" in present else []) + sorted(present - {"paper"})


