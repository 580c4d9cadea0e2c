"""Structured, validated configuration of the Hydra pipeline (``conf/``).

Two layers:

1. *Schema* (this module's ``*Conf`` dataclasses, registered in Hydra's ConfigStore as
   ``pso_payload_schema``; ``conf/config.yaml`` lists it first in its defaults). Every group file
   is merged into a typed, closed node, so a typo in a key, a wrong type or a choice outside an
   enum fails at compose time. :func:`check_overrides` repeats the key check on the command line
   *before* Hydra runs, with the valid keys (and a close match) in the message.
2. *Physics* (:func:`build`): the composed config becomes the module dataclasses
   (``PSOConfig``, ``VehicleParams``, ``ControlParams``, ``LeaderParams``, ``SimConfig``,
   ``LayoutParams``), whose ``__post_init__`` refuses non-physical values; the message is
   re-raised as :class:`ConfigError` naming the config key. This happens before any simulation.

``config_hash`` identifies a job's results: it hashes everything that changes them (the whole
task config except ``job.*``, which holds runtime switches such as resume, threads, progress).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import hashlib
import json
import re
import types
import typing
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, List, Optional

from omegaconf import MISSING, DictConfig, OmegaConf

from .attitude_control import SCALINGS, AttitudeControlParams
from .closed_loop import DISTURBANCES, ControlParams, SimConfig
from .layouts import LAYOUTS, LayoutParams
from .leader import LeaderParams
from .plant import VehicleParams
from .position_control import PositionControlParams
from .pso import BOUNDARIES, NAN_POLICIES, TVIW_SCHEDULES, VARIANTS, PSOConfig

SCHEMA_NAME = "pso_payload_schema"
# The shipped configs: src/pso_payload/conf is a symlink to the repository's conf/ (package data
# in a wheel, where it becomes a real directory); an absolute path works from any cwd.
CONF_DIR = Path(__file__).resolve().parent / "conf"
GROUPS = ("variant", "layout", "vehicle", "control", "planner", "pso", "sim", "experiment")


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


# --------------------------------------------------------------------------- schema
#
# The group schemas are generated from the module dataclasses (field names, types and defaults),
# so a field added to e.g. SimConfig is a config key at once and the defaults cannot drift:
# ``sim=default`` *is* ``SimConfig()``. Tuples become lists; string fields with a fixed set of
# choices become enums.

_CHOICES = {"variant": VariantName, "tviw_schedule": TviwSchedule, "boundary": Boundary,
            "nan_policy": NanPolicy, "scaling": Scaling, "disturbance": Disturbance}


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


def _schema(name: str, cls, *, only=None, exclude=(), rename=None, optional=False, extra=(), doc=""):
    """A schema dataclass mirroring ``cls`` (see above); ``optional``: every field None by default."""
    rename = rename or {}
    hints = typing.get_type_hints(cls)
    defaults = cls()
    specs = list(extra)
    for f in dataclasses.fields(cls):
        if (only is not None and f.name not in only) or f.name in exclude:
            continue
        key = rename.get(f.name, f.name)
        t, value = _oc_type(hints[f.name]), getattr(defaults, f.name)
        if f.name in _CHOICES:
            t, value = _CHOICES[f.name], _CHOICES[f.name](value)
        if optional:
            t, value = Optional[t], None
        if isinstance(value, (tuple, list)):
            specs.append((key, t, field(default_factory=functools.partial(_listify, value))))
        else:
            specs.append((key, t, field(default=value)))
    new = dataclasses.make_dataclass(name, specs)
    new.__module__ = __name__
    new.__doc__ = doc or f"Schema of {cls.__module__}.{cls.__name__}."
    new.__qualname__ = name
    globals()[name] = new  # picklable by reference (joblib, ray and submitit pickle the config)
    return new


PSO_GROUP_FIELDS = ("particles", "iterations", "v_max_fraction", "boundary", "nan_policy")
# variant.*: the variant's name and coefficients (every other PSOConfig field)
VariantConf = _schema("VariantConf", PSOConfig, exclude=PSO_GROUP_FIELDS, rename={"variant": "name"},
                      doc="variant.*: optimiser variant (pso.VARIANTS) and its coefficients (unused ones ignored).")
# pso.*: budget and swarm mechanics shared by every variant
PSOConf = _schema("PSOConf", PSOConfig, only=PSO_GROUP_FIELDS,
                  doc="pso.*: budget (particles x iterations evaluations) and swarm mechanics.")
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


@dataclass
class ControlConf:
    """control.*: closed_loop.ControlParams(position, attitude)."""

    position: PositionConf = field(default_factory=PositionConf)
    attitude: AttitudeConf = field(default_factory=AttitudeConf)


@dataclass
class JobConf:
    """job.*: runtime switches; not part of the config hash (they do not change results)."""

    resume: bool = True  # skip when complete outputs exist for the same config hash
    record: bool = True  # write recording.rrd
    threads: Optional[int] = None  # numba threads; null = from NUMBA/OMP/SLURM env, else all cores
    progress: bool = True  # tqdm bar (shown on a terminal only)


@dataclass
class PipelineConf:
    variant: VariantConf = field(default_factory=VariantConf)
    layout: LayoutConf = MISSING
    vehicle: VehicleConf = field(default_factory=VehicleConf)
    control: ControlConf = field(default_factory=ControlConf)
    planner: PlannerConf = field(default_factory=PlannerConf)
    pso: PSOConf = field(default_factory=PSOConf)
    sim: SimConf = field(default_factory=SimConf)
    seed: int = 0  # optimiser seed (numpy Generator); the obstacle layout has its own (layout.seed)
    job: JobConf = field(default_factory=JobConf)


def register() -> None:
    """Store the schema in Hydra's ConfigStore (idempotent)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=SCHEMA_NAME, node=PipelineConf)


register()


# --------------------------------------------------------------------------- command-line keys


def _fields(cls) -> dict[str, Any]:
    return {f.name: f for f in dataclasses.fields(cls)}


def _schema_child(cls, name: str):
    t = typing.get_type_hints(cls)[name]
    return t if dataclasses.is_dataclass(t) else None


def check_key(key: str) -> None:
    """Raise ConfigError if the dotted ``key`` is not in the schema (valid keys in the message)."""
    cls, path = PipelineConf, []
    for part in key.split("."):
        names = _fields(cls) if cls is not None else {}
        if cls is None or part not in names:
            where = ".".join(path) or "the top level"
            if cls is None:
                raise ConfigError(f"unknown config key {key!r}: {'.'.join(path)} is a value, not a group of keys")
            close = difflib.get_close_matches(part, list(names), n=1)
            hint = f" (did you mean {'.'.join([*path, close[0]])!r}?)" if close else ""
            raise ConfigError(f"unknown config key {key!r}{hint}; valid keys under {where}: {', '.join(names)}")
        path.append(part)
        cls = _schema_child(cls, part)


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


# --------------------------------------------------------------------------- build


@dataclass(frozen=True)
class JobSpec:
    """The validated module dataclasses of one job."""

    variant: str
    seed: int
    layout: str
    layout_seed: Optional[int]
    layout_overrides: dict
    pso: PSOConfig
    vehicle: VehicleParams
    control: ControlParams
    planner: LeaderParams
    sim: SimConfig

    def scenario(self):
        """Build the layout (may raise RuntimeError for an infeasible override)."""
        from .layouts import make_layout

        return make_layout(self.layout, seed=self.layout_seed, **self.layout_overrides)


_PSO_GROUP = {f.name for f in dataclasses.fields(PSOConf)}
_FIRST_WORD = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)")


def _plain(node) -> Any:
    return OmegaConf.to_container(node, resolve=True, enum_to_str=True) if isinstance(node, DictConfig) else node


def _tuples(d: dict) -> dict:
    return {k: (tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v)
            for k, v in d.items()}


def _check_lengths(key: str, cls, kwargs: dict) -> None:
    """Fixed-length tuple fields (``tuple[float, float, float]``) need exactly that many entries."""
    hints = typing.get_type_hints(cls)
    for name, value in kwargs.items():
        t = hints.get(name)
        args = typing.get_args(t)
        if typing.get_origin(t) is tuple and args and Ellipsis not in args and isinstance(value, (tuple, list)):
            if len(value) != len(args):
                raise ConfigError(f"{key}.{name} must have {len(args)} entries, got {len(value)}: {list(value)}")


def _make(key: str, cls, kwargs: dict):
    _check_lengths("pso" if cls is PSOConfig else key, cls, kwargs)
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        if cls is PSOConfig:  # pso.py names bare fields: map them to the config key
            m = _FIRST_WORD.match(msg)
            if m and m.group(1) in {f.name for f in dataclasses.fields(PSOConfig)}:
                group = "pso" if m.group(1) in _PSO_GROUP else "variant"
                if m.group(1) == "variant":
                    msg = "variant.name" + msg[len("variant"):]
                else:
                    msg = f"{group}.{msg}"
        elif cls is LayoutParams:
            msg = msg.replace("LayoutParams.", "layout.")
        if not msg.startswith(tuple(f"{g}." for g in GROUPS)):
            msg = f"{key}: {msg}"
        raise ConfigError(msg) from exc


def _check_unknown(node: dict, cls, path: str = "") -> None:
    """Every key of the composed config must be in the schema (catches ``+key=value`` typos)."""
    names = _fields(cls)
    for k, val in node.items():
        where = f"{path}.{k}" if path else k
        if k not in names:
            close = difflib.get_close_matches(k, list(names), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"unknown config key {where!r}{hint}; valid keys under {path or 'the top level'}: "
                              f"{', '.join(names)}")
        child = _schema_child(cls, k)
        if child is not None and isinstance(val, dict):
            _check_unknown(val, child, where)


def build(cfg: DictConfig) -> JobSpec:
    """Turn a composed config into validated module dataclasses; ConfigError names the key."""
    c = _plain(cfg)
    c.pop("hydra", None)
    _check_unknown(c, PipelineConf)
    missing = [g for g in ("variant", "layout", "vehicle", "control", "planner", "pso", "sim") if g not in c]
    if missing:
        raise ConfigError(f"config lacks group(s) {missing}; compose it from conf/config.yaml")
    v, p = c["variant"], c["pso"]
    pso = _make("variant", PSOConfig, dict(
        variant=v["name"], particles=p["particles"], iterations=p["iterations"], w=v["w"], w_min=v["w_min"],
        w_max=v["w_max"], c1=v["c1"], c2=v["c2"], alpha=v["alpha"], tviw_schedule=v["tviw_schedule"],
        v_max_fraction=p["v_max_fraction"], boundary=p["boundary"], nan_policy=p["nan_policy"]))
    vehicle = _make("vehicle", VehicleParams, _tuples(c["vehicle"]))
    control = ControlParams(
        position=_make("control.position", PositionControlParams, _tuples(c["control"]["position"])),
        attitude=_make("control.attitude", AttitudeControlParams, _tuples(c["control"]["attitude"])))
    planner = _make("planner", LeaderParams, dict(c["planner"]))
    sim = _make("sim", SimConfig, _tuples(c["sim"]))
    lay = dict(c["layout"])
    name, layout_seed = lay.pop("name"), lay.pop("seed")
    overrides = {k: val for k, val in _tuples(lay).items() if val is not None}
    params = {k: val for k, val in overrides.items() if k not in ("start", "target")}
    if params:  # validate the overridden LayoutParams now, before any simulation
        from .layouts import layout_params

        _make("layout", LayoutParams, {**dataclasses.asdict(layout_params(name)), **params})
    seed = c.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
    return JobSpec(variant=pso.variant, seed=seed, layout=name, layout_seed=layout_seed,
                   layout_overrides=overrides, pso=pso, vehicle=vehicle, control=control, planner=planner, sim=sim)


def config_hash(cfg: DictConfig) -> str:
    """sha256 (first 16 hex digits) of the resolved task config without ``job`` and ``hydra``."""
    c = _plain(cfg)
    c = {k: val for k, val in c.items() if k not in ("job", "hydra")}
    text = json.dumps(c, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def compose(overrides: list[str] | None = None, config_name: str = "config", return_hydra_config: bool = False):
    """Compose the shipped config with Hydra's compose API (tests, notebooks, scripts)."""
    from hydra import compose as _compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return _compose(config_name=config_name, overrides=list(overrides or []),
                        return_hydra_config=return_hydra_config)
