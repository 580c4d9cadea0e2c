"""Schema of the Hydra pipeline's configuration (``conf/``), generated from the module dataclasses.

Every group file is merged into a typed, closed node (``*Conf`` dataclasses, registered in
Hydra's ConfigStore as ``pso_payload_schema``; ``conf/config.yaml`` lists it first in its
defaults), so a typo in a key, a wrong type or a choice outside an enum fails at compose time.
:func:`check_overrides` repeats the key check on the command line *before* Hydra runs, with the
valid keys (and a close match) in the message. Physical validation is config.build's job.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import types
import typing
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, List, Optional

from omegaconf import MISSING

from ..optim.base import NAN_POLICIES, Budget
from ..optim.pso import BOUNDARIES, TVIW_SCHEDULES
from ..optim.registry import REGISTRY, VARIANTS
from ..optim.space import SPACES, SearchSpace
from ..sim.attitude_control import SCALINGS, AttitudeControlParams
from ..sim.cost import COST_KINDS, CostConfig
from ..sim.layouts import LAYOUTS, LayoutParams
from ..sim.leader import FEEDBACK, LeaderParams
from ..sim.shaper import SHAPERS
from ..sim.plant import VehicleParams
from ..sim.position_control import PositionControlParams
from ..sim.scenario_draws import AGGREGATES, DISTRIBUTIONS, ScenarioConfig
from ..sim.sim_config import DISTURBANCES, SimConfig

SCHEMA_NAME = "pso_payload_schema"
# The shipped configs: src/pso_payload/conf is a symlink to the repository's conf/ (package data
# in a wheel, where it becomes a real directory); an absolute path works from any cwd.
CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
GROUPS = ("variant", "layout", "vehicle", "control", "planner", "budget", "optim", "sim", "cost", "scenario",
          "experiment")


class ConfigError(ValueError):
    """A config key or value is invalid; the message names the key and what is allowed."""


def _enum(name: str, values) -> type[Enum]:
    return Enum(name, {v: v for v in values}, module=__name__, qualname=name)


# Enums make OmegaConf reject values outside the allowed set with the set in the message.
VariantName = _enum("VariantName", VARIANTS)
LayoutName = _enum("LayoutName", LAYOUTS)
TviwSchedule = _enum("TviwSchedule", TVIW_SCHEDULES)
Boundary = _enum("Boundary", BOUNDARIES)
NanPolicy = _enum("NanPolicy", NAN_POLICIES)
Scaling = _enum("Scaling", SCALINGS)
Disturbance = _enum("Disturbance", DISTURBANCES)
CostKind = _enum("CostKind", COST_KINDS)
Distribution = _enum("Distribution", DISTRIBUTIONS)
Aggregate = _enum("Aggregate", AGGREGATES)
Feedback = _enum("Feedback", FEEDBACK)
Shaper = _enum("Shaper", SHAPERS)
SpaceName = _enum("SpaceName", SPACES)


# --------------------------------------------------------------------------- schema
#
# The group schemas are generated from the module dataclasses (field names, types and defaults),
# so a field added to e.g. SimConfig is a config key at once and the defaults cannot drift:
# ``sim=default`` *is* ``SimConfig()``. Tuples become lists; string fields with a fixed set of
# choices become enums.

_CHOICES = {"variant": VariantName, "tviw_schedule": TviwSchedule, "boundary": Boundary,
            "nan_policy": NanPolicy, "scaling": Scaling, "disturbance": Disturbance, "kind": CostKind,
            "feedback": Feedback, "shaper": Shaper, "distribution": Distribution, "aggregate": Aggregate}


def _oc_type(t):
    """Python annotation -> an OmegaConf-supported annotation."""
    origin, args = typing.get_origin(t), typing.get_args(t)
    if t in (int, float, bool, str):
        return t
    if t in (tuple, list):
        return List[Any]
    if origin in (tuple, list):
        inner = [a for a in args if a is not Ellipsis]
        if inner and all(a == inner[0] for a in inner) and inner[0] in (int, float, bool, str):
            return List[inner[0]]
        return List[Any]
    if origin in (typing.Union, types.UnionType) and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        return Optional[_oc_type(rest[0])] if len(rest) == 1 else Any
    return Any


def _listify(v):
    return [_listify(x) for x in v] if isinstance(v, (tuple, list)) else v


def _schema(name: str, *classes, only=None, exclude=(), rename=None, optional=False, extra=(), doc=""):
    """A schema dataclass mirroring the fields of ``classes`` (the first one wins on a shared name);
    ``optional``: every field None by default."""
    rename = rename or {}
    specs = list(extra)
    seen = {s[0] for s in specs}
    for cls in classes:
        specs += _fields_of(cls, only, exclude, rename, optional, seen)
    new = dataclasses.make_dataclass(name, specs)
    new.__module__ = __name__
    new.__doc__ = doc or f"Schema of {', '.join(f'{c.__module__}.{c.__name__}' for c in classes)}."
    new.__qualname__ = name
    globals()[name] = new  # picklable by reference (joblib, ray and submitit pickle the config)
    return new


def _fields_of(cls, only, exclude, rename, optional, seen: set) -> list:
    hints = typing.get_type_hints(cls)
    defaults = cls()
    specs = []
    for f in dataclasses.fields(cls):
        if (only is not None and f.name not in only) or f.name in exclude or rename.get(f.name, f.name) in seen:
            continue
        key = rename.get(f.name, f.name)
        t, value = _oc_type(hints[f.name]), getattr(defaults, f.name)
        if f.name in _CHOICES:
            t, value = _CHOICES[f.name], _CHOICES[f.name](value)
        if optional:
            t, value = Optional[t], None
        seen.add(key)
        if isinstance(value, (tuple, list)):
            specs.append((key, t, field(default_factory=functools.partial(_listify, value))))
        else:
            specs.append((key, t, field(default=value)))
    return specs


BUDGET_FIELDS = tuple(f.name for f in dataclasses.fields(Budget))  # particles, iterations, nan_policy, pruning
OPTIMISER_CONFIGS = tuple(dict.fromkeys(e.config for e in REGISTRY.values()))
# variant.*: the variant's name and the settings of every optimiser (each takes its own, see
# optim.registry.make_config; the swarm mechanics v_max_fraction and boundary are the PSO variants')
VariantConf = _schema("VariantConf", *OPTIMISER_CONFIGS, exclude=BUDGET_FIELDS, rename={"variant": "name"},
                      doc="variant.*: optimiser variant (optim.registry.VARIANTS) and its settings (unused ones ignored).")
# budget.*: optim.base.Budget, the budget of every optimiser (particles x iterations evaluations)
BudgetConf = _schema("BudgetConf", Budget,
                     doc="budget.*: particles x iterations evaluations of any optimiser, non-finite policy, pruning.")
# keys of the former ``pso`` group (before issue 22) -> their keys now, named in the error for an old key
RENAMED = {"pso": "budget", **{f"pso.{k}": f"budget.{k}" for k in BUDGET_FIELDS},
           **{f"pso.{k}": f"variant.{k}" for k in ("v_max_fraction", "boundary")}}
# layout.*: a named layout; every LayoutParams field is an optional override (null = keep the named layout's)
LayoutConf = _schema("LayoutConf", LayoutParams, optional=True, extra=(
    ("name", LayoutName, field(default=MISSING)),
    ("seed", Optional[int], field(default=None)),  # obstacle draw; null = the layout's fixed seed
    ("start", Optional[List[float]], field(default=None)),  # payload start [m]; null = paper start
    ("target", Optional[List[float]], field(default=None)),  # payload target [m]; null = paper target
), doc="layout.*: named layout (layouts.make_layout); null fields keep the named layout's LayoutParams.")
VehicleConf = _schema("VehicleConf", VehicleParams)
PositionConf = _schema("PositionConf", PositionControlParams)
AttitudeConf = _schema("AttitudeConf", AttitudeControlParams)
PlannerConf = _schema("PlannerConf", LeaderParams)
SimConf = _schema("SimConf", SimConfig)
CostConf = _schema("CostConf", CostConfig)
ScenarioConf = _schema("ScenarioConf", ScenarioConfig)


_SPACE_DEFAULTS = {f.name: f.default for f in dataclasses.fields(SearchSpace)}


@dataclass
class OptimConf:
    """optim.*: optim.space.SearchSpace, the coordinates every optimiser searches (docs/model.md §13); the box in
    gain units, one number for all six gains or a list of six."""

    space: SpaceName = SpaceName(_SPACE_DEFAULTS["kind"])  # log: log10(gain) | linear: the gain itself
    lower: Any = _SPACE_DEFAULTS["lower"]  # [gain units] a number or a list of 6
    upper: Any = _SPACE_DEFAULTS["upper"]


@dataclass
class ControlConf:
    """control.*: sim.control.ControlParams(position, attitude)."""

    position: PositionConf = field(default_factory=PositionConf)
    attitude: AttitudeConf = field(default_factory=AttitudeConf)


@dataclass
class JobConf:
    """job.*: runtime switches; not part of the config hash (they do not change results)."""

    resume: bool = True  # skip when complete outputs exist for the same config hash
    record: bool = True  # write recording.rrd
    threads: Optional[int] = None  # numba threads; null = from NUMBA/OMP/SLURM env, else all cores
    progress: bool = True  # tqdm bar (shown on a terminal only)
    journal: bool = True  # journal every fitness call; a rerun of a killed job replays it (pipeline/journal.py)
    # refuse a job whose estimated particle-steps (evaluations x horizon / dt) exceed this; null = no limit
    max_flight_steps: Optional[int] = 1_000_000_000
    # refuse a job whose estimated memory (pipeline/memory.py) exceeds this [GiB]; null = 80 % of the machine's
    max_memory: Optional[float] = None


@dataclass
class PipelineConf:
    variant: VariantConf = field(default_factory=VariantConf)
    layout: LayoutConf = MISSING
    vehicle: VehicleConf = field(default_factory=VehicleConf)
    control: ControlConf = field(default_factory=ControlConf)
    planner: PlannerConf = field(default_factory=PlannerConf)
    budget: BudgetConf = field(default_factory=BudgetConf)
    optim: OptimConf = field(default_factory=OptimConf)
    sim: SimConf = field(default_factory=SimConf)
    cost: CostConf = field(default_factory=CostConf)
    scenario: ScenarioConf = field(default_factory=ScenarioConf)
    seed: int = 0  # optimiser seed (numpy Generator); the obstacle layout has its own (layout.seed)
    job: JobConf = field(default_factory=JobConf)


def register() -> None:
    """Store the schema in Hydra's ConfigStore (idempotent)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=SCHEMA_NAME, node=PipelineConf)


register()


# --------------------------------------------------------------------------- command-line keys


def schema_fields(cls) -> dict[str, Any]:
    return {f.name: f for f in dataclasses.fields(cls)}


def schema_child(cls, name: str):
    t = typing.get_type_hints(cls)[name]
    return t if dataclasses.is_dataclass(t) else None


def check_key(key: str) -> None:
    """Raise ConfigError if the dotted ``key`` is not in the schema (valid keys in the message)."""
    old = next((o for o in (key, key.split(".")[0]) if o in RENAMED), None)
    if old is not None:
        raise ConfigError(f"unknown config key {key!r}: the pso group is now budget (budget.particles, "
                          f"budget.iterations, budget.nan_policy, budget.pruning) and variant (variant.v_max_fraction, "
                          f"variant.boundary); use {RENAMED.get(key, RENAMED[old])!r}")
    cls, path = PipelineConf, []
    for part in key.split("."):
        names = schema_fields(cls) if cls is not None else {}
        if cls is None or part not in names:
            where = ".".join(path) or "the top level"
            if cls is None:
                raise ConfigError(f"unknown config key {key!r}: {'.'.join(path)} is a value, not a group of keys")
            listed = [*names, *(g for g in GROUPS if g not in names)] if not path else list(names)  # + experiment
            close = difflib.get_close_matches(part, listed, n=1)
            hint = f" (did you mean {'.'.join([*path, close[0]])!r}?)" if close else ""
            raise ConfigError(f"unknown config key {key!r}{hint}; valid keys under {where}: {', '.join(listed)}")
        path.append(part)
        cls = schema_child(cls, part)


def check_overrides(argv: list[str]) -> None:
    """Check the keys of command-line overrides against the schema before Hydra composes.

    Skips hydra options and flags, ``hydra.*`` keys, group choices (``variant=tviw``) and
    deletions (``~key``); appends (``+key=v``) are checked too, the schema being closed. Hydra
    itself reports unknown group options with the list of available ones.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    items = [a for a in argv if not a.startswith("-") and "=" in a]
    try:
        overrides = OverridesParser.create().parse_overrides(items)
    except Exception:  # let Hydra report syntax errors itself
        return
    for o in overrides:
        key = o.key_or_group
        if key.startswith("hydra") or o.package is not None or o.is_delete():
            continue
        if key in GROUPS or "/" in key:
            continue
        check_key(key)  # also for +key / ++key: the schema is closed, an appended key is a typo too


