"""A study config (``conf/study/<name>.yaml``) -> its planned sweeps.

A study file holds the study's parameters (seeds, layouts, variants, budgets, experiment, launcher,
workers, sweep and report directories, ...), each settable with ``--set KEY=VALUE``, and refers to
them with OmegaConf interpolations in

* ``sweeps``: a list of ``{name, dir, overrides, grid, split}``. ``overrides`` are fixed task
  overrides; ``grid`` maps a config key to a value or a list (the product is swept; a null value
  leaves the key out, an empty list plans no job). ``budget.evaluations`` is a study key: it
  becomes ``budget.iterations`` = evaluations / ``budget.particles`` (an exact multiple).
  ``split: budget`` sends the variants whose run does not depend on the total budget
  (``Entry.budget_prefix``) to ``<dir>/prefix`` at the largest budget only (the report reads the
  smaller ones off their convergence history), NGOpt to ``<dir>/ngopt`` and the others to
  ``<dir>/budgets``;
* ``report``: ``{module, args, options, repeated}``, a report CLI (``pipeline/study/execute.py``);
* ``evaluate`` (optional): the held-out evaluation step.

Resolvers for the grids: ``${study.range:N}`` (0 .. N-1), ``${study.only:LIST,X}`` ([X] if X is in
LIST, else []), ``${study.without:LIST,X}``, ``${study.times:A,B}`` (A x B).

Every NGOpt job is checked against the installed nevergrad/numpy (``optim.ngopt.choice_for``): a
budget at which NGOpt picks an algorithm that fails there is left out with a note, as is NGOpt
when nevergrad is not installed. A planned job is a dict of overrides; the jobs of one directory
are regrouped into as few Hydra sweeps (products) as they need (:func:`regroup`).
"""

from __future__ import annotations

import functools
import importlib.util
import itertools
from dataclasses import dataclass
from pathlib import Path

import yaml
from omegaconf import DictConfig, ListConfig, OmegaConf

from ..schema import CONF_DIR

STUDY_DIR = CONF_DIR / "study"
REQUIRED = ("sweep_dir", "out", "launcher", "workers", "record", "overrides", "sweeps", "report")
EVALUATIONS = "budget.evaluations"
SPLIT_DIRS = ("prefix", "budgets", "ngopt")


class StudyError(ValueError):
    """A study config or ``--set`` value is invalid; the message names the key and what is allowed."""


@dataclass(frozen=True)
class Sweep:
    """One Hydra sweep: ``fixed`` task overrides and the product of ``axes`` (key, values), into ``dir``."""

    name: str
    dir: Path
    fixed: tuple[str, ...]
    axes: tuple[tuple[str, tuple[str, ...]], ...]

    def jobs(self) -> list[dict[str, str]]:
        keys = [k for k, _ in self.axes]
        return [dict(zip(keys, vals)) for vals in itertools.product(*(v for _, v in self.axes))]

    def size(self) -> int:
        n = 1
        for _, values in self.axes:
            n *= len(values)
        return n

    def overrides(self) -> list[str]:
        """The task overrides of the sweep's command (``key=v1,v2,...`` per axis)."""
        return [*self.fixed, *(f"{k}={','.join(v)}" for k, v in self.axes)]


@dataclass(frozen=True)
class Study:
    name: str
    cfg: dict  # the resolved study config
    root: Path  # relative directories are relative to it (and the stages run there)
    sweeps: tuple[Sweep, ...]
    notes: tuple[str, ...]
    hydra_overrides: tuple[str, ...]  # hydra.* overrides of ``overrides`` (not part of a job's config)

    @property
    def dirs(self) -> list[Path]:
        """The planned sweep directories, in order."""
        return list(dict.fromkeys(s.dir for s in self.sweeps))

    def path(self, p) -> Path:
        return Path(p) if Path(p).is_absolute() else self.root / p


def names() -> list[str]:
    return sorted(p.stem for p in STUDY_DIR.glob("*.yaml"))


def _register_resolvers() -> None:
    for name, fn in {"range": lambda n: list(range(int(n))),
                     "only": lambda xs, x: [x] if x in list(xs) else [],
                     "without": lambda xs, x: [v for v in xs if v != x],
                     "times": lambda a, b: a * b}.items():
        if not OmegaConf.has_resolver(f"study.{name}"):
            OmegaConf.register_new_resolver(f"study.{name}", fn)


def _value(text: str, current):
    """A ``--set`` value: YAML (``[a, b]``, ``3``, ``null``); ``a,b`` for a list key is a list."""
    value = yaml.safe_load(text) if text.strip() else ""
    if isinstance(current, (list, ListConfig)) and isinstance(value, (str, int, float)) and not isinstance(value, bool):
        value = [yaml.safe_load(x) for x in str(text).split(",") if x.strip()]
    return value


def _text(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return "null" if v is None else str(v)


def load_config(name: str, settings=()) -> DictConfig:
    """The study file with ``settings`` applied: ``KEY=VALUE`` strings or (key, value) pairs."""
    _register_resolvers()
    path = STUDY_DIR / f"{name}.yaml"
    if not path.is_file():
        raise StudyError(f"no study {name!r}; the studies are: {', '.join(names())} (conf/study/*.yaml)")
    cfg = OmegaConf.load(path)
    missing = [k for k in REQUIRED if k not in cfg]
    if missing:
        raise StudyError(f"{path}: lacks the key(s) {missing}")
    for item in settings:
        key, raw = item.split("=", 1) if isinstance(item, str) else item
        sentinel = object()
        current = OmegaConf.select(cfg, key, default=sentinel, throw_on_missing=False)
        if current is sentinel:
            params = [k for k in cfg if k not in ("sweeps", "report", "evaluate", "description")]
            raise StudyError(f"unknown study key {key!r} for study {name}; the keys are: {', '.join(params)}"
                             + (", evaluate.*" if "evaluate" in cfg else ""))
        OmegaConf.update(cfg, key, _value(raw, current) if isinstance(raw, str) else raw, merge=False)
    return cfg


def load(name: str, settings=(), root: Path | None = None) -> Study:
    """Load study ``name`` and plan its sweeps; StudyError names the key and what is allowed."""
    cfg = load_config(name, settings)
    try:
        c = OmegaConf.to_container(cfg, resolve=True)
    except Exception as exc:  # noqa: BLE001 (OmegaConf's interpolation and resolver errors)
        raise StudyError(f"study {name}: {exc}") from None
    root = Path(root or Path.cwd()).resolve()
    extra = [str(o) for o in c["overrides"] or []]
    hydra_overrides = tuple(o for o in extra if o.startswith("hydra"))
    task = [o for o in extra if not o.startswith("hydra")]
    sweeps, notes = [], []
    for spec in c["sweeps"]:
        planned, why = plan_sweep(spec, task, root)
        sweeps += planned
        notes += why
    return Study(name, c, root, tuple(sweeps), tuple(dict.fromkeys(notes)), hydra_overrides)


def _axis(value) -> tuple[str, ...] | None:
    if value is None:
        return None
    return tuple(_text(v) for v in value) if isinstance(value, (list, tuple)) else (_text(value),)


def plan_sweep(spec: dict, extra: list[str], root: Path) -> tuple[list[Sweep], list[str]]:
    """The sweeps of one ``sweeps`` entry and notes on what was left out."""
    name, split = str(spec.get("name", "")), spec.get("split")
    if split not in (None, "budget"):
        raise StudyError(f"sweep {name}: split must be null or 'budget', got {split!r}")
    d = Path(str(spec["dir"]))
    d = d if d.is_absolute() else root / d
    fixed = tuple(str(o) for o in spec.get("overrides") or []) + tuple(extra)
    axes = [(k, v) for k, v in ((str(k), _axis(v)) for k, v in (spec.get("grid") or {}).items()) if v is not None]
    jobs = [dict(zip([k for k, _ in axes], vals)) for vals in itertools.product(*(v for _, v in axes))]
    jobs = [_iterations(j, name) for j in jobs]
    for j in jobs:
        _check_variant(j.get("variant"), name)
        _check_groups(j, name)
    jobs, notes = ngopt_filter(jobs, fixed)
    keys = list(jobs[0]) if jobs else []
    if split is None:
        return regroup(name, d, fixed, keys, jobs), notes
    routed: dict[str, list] = {k: [] for k in SPLIT_DIRS}
    longest = max((int(j["budget.iterations"]) for j in jobs), default=0)
    for j in jobs:
        if j.get("variant") == "ngopt":
            routed["ngopt"].append(j)
        elif _prefix(j.get("variant")):
            if int(j["budget.iterations"]) == longest:
                routed["prefix"].append(j)
        else:
            routed["budgets"].append(j)
    return [s for sub, js in routed.items() for s in regroup(sub, d / sub, fixed, keys, js)], notes


def _iterations(job: dict[str, str], sweep: str) -> dict[str, str]:
    """``budget.evaluations`` -> ``budget.iterations`` (evaluations / budget.particles, exactly)."""
    if EVALUATIONS not in job:
        return job
    if "budget.particles" not in job:
        raise StudyError(f"sweep {sweep}: a grid with {EVALUATIONS} needs budget.particles in the grid too")
    e, p = int(job[EVALUATIONS]), int(job["budget.particles"])
    if p < 1 or e < p or e % p:
        raise StudyError(f"sweep {sweep}: {EVALUATIONS} must be multiples of budget.particles = {p} (a budget is "
                         f"particles x iterations), got {e}")
    return {("budget.iterations" if k == EVALUATIONS else k): (str(e // p) if k == EVALUATIONS else v)
            for k, v in job.items()}


def _check_variant(variant, sweep: str) -> None:
    if variant is None:
        return
    from ...optim.registry import entry

    try:
        entry(variant)
    except ValueError as exc:
        raise StudyError(f"sweep {sweep}: variant: {exc}") from None


def _check_groups(job: dict[str, str], sweep: str) -> None:
    """A grid value of a config group (``planner``, ``layout``, ...: a directory of conf/) names one of its files."""
    for key, value in job.items():
        group = CONF_DIR / key
        if "." in key or key == "variant" or not group.is_dir():
            continue
        if not (group / f"{value}.yaml").is_file():
            allowed = ", ".join(sorted(p.stem for p in group.glob("*.yaml")))
            raise StudyError(f"sweep {sweep}: {key} must be one of {allowed} (conf/{key}/), got {value!r}")


def _prefix(variant) -> bool:
    from ...optim.registry import entry

    return variant is not None and entry(variant).budget_prefix


def ngopt_filter(jobs: list[dict[str, str]], fixed: tuple[str, ...]) -> tuple[list[dict[str, str]], list[str]]:
    """Leave out the NGOpt jobs that cannot run here (no nevergrad, or a choice that fails), with notes."""
    if not any(j.get("variant") == "ngopt" for j in jobs):
        return jobs, []
    if importlib.util.find_spec("nevergrad") is None:
        return ([j for j in jobs if j.get("variant") != "ngopt"],
                ["ngopt left out: nevergrad is not installed (pip install 'pso-payload[nevergrad]')"])
    from ...optim.base import Budget
    from ...optim.ngopt import choice_for
    from ...sim.gains import GAIN_NAMES

    keep, notes = [], []
    for j in jobs:
        if j.get("variant") == "ngopt":
            p, k, _ = job_budget(j, fixed)
            choice, reason = choice_for(len(GAIN_NAMES) + len(tuned_of(j)), Budget(p, k))
            if reason:
                notes.append(f"ngopt left out at {p * k} evaluations: NGOpt chooses {choice!r}, which fails with "
                             "this nevergrad/numpy (docs/model.md §7)")
                continue
        keep.append(j)
    return keep, notes


def tuned_of(job: dict[str, str]) -> list:
    """The planner parameters a planned job tunes beside the six gains: ``planner.tune`` of its planner preset
    (conf/planner/<name>.yaml), or its own ``planner.tune`` override."""
    from omegaconf import OmegaConf

    from ..schema import CONF_DIR

    if "planner.tune" in job:
        return list(OmegaConf.create(f"t: {job['planner.tune']}")["t"] or [])
    path = CONF_DIR / "planner" / f"{job.get('planner', 'default')}.yaml"
    node = OmegaConf.load(path) if path.is_file() else {}
    return list(node.get("tune", []) or [])


def job_budget(job: dict[str, str], fixed: tuple[str, ...]) -> tuple[int, int, int]:
    """(particles, iterations, training scenarios K) of a planned job: its own values, else its sweep's config."""
    base = _base(fixed) if any(k not in job for k in ("budget.particles", "budget.iterations", "scenario.train")) \
        else (0, 0, 0)
    return (int(job.get("budget.particles", base[0])), int(job.get("budget.iterations", base[1])),
            int(job.get("scenario.train", base[2])))


@functools.lru_cache(maxsize=None)
def _base(fixed: tuple[str, ...]) -> tuple[int, int, int]:
    from ..config import compose
    from ..run import describe

    try:
        cfg = compose([o for o in fixed if not o.startswith("hydra")])
    except Exception as exc:  # noqa: BLE001 (Hydra and OmegaConf raise many types)
        raise StudyError(f"the overrides {list(fixed)}: {describe(exc)}") from None
    return int(cfg.budget.particles), int(cfg.budget.iterations), int(cfg.scenario.train)


def regroup(name: str, d: Path, fixed: tuple[str, ...], keys: list[str], jobs: list[dict[str, str]]) -> list[Sweep]:
    """As few products (Hydra sweeps) as cover exactly ``jobs``: for each key from the last, products
    equal on every other key are merged (their values of that key joined, in the order of ``jobs``)."""
    prods: list[dict[str, list[str]]] = [{k: [j[k]] for k in keys} for j in jobs]
    for key in reversed(keys):
        merged: dict[tuple, dict[str, list[str]]] = {}
        for p in prods:
            sig = tuple((k, tuple(p[k])) for k in keys if k != key)
            if sig in merged:
                merged[sig][key] += [v for v in p[key] if v not in merged[sig][key]]
            else:
                merged[sig] = {k: list(v) for k, v in p.items()}
        prods = list(merged.values())
    return [Sweep(name, d, fixed, tuple((k, tuple(p[k])) for k in keys)) for p in prods]


def describe(sweep: Sweep) -> str:
    """``sweep NAME: variant classic,de x layout paper x 2 seed(s) = 4 jobs``."""
    parts = [f"{len(v)} seed(s)" if k == "seed" else f"{k} {','.join(v)}" for k, v in sweep.axes]
    return f"sweep {sweep.name or sweep.dir.name}: {' x '.join(parts) or 'one job'} = {sweep.size()} jobs"
