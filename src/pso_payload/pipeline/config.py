"""Validated configuration of a pipeline job: composed Hydra config -> module dataclasses.

The schema layer (schema.py) fixes the keys and types. :func:`build` turns a composed config
into the module dataclasses (the optimiser's config and ``Budget``, ``VehicleParams``,
``ControlParams``, ``LeaderParams``, ``SimConfig``, ``LayoutParams``), whose ``__post_init__``
refuses non-physical values; the message is re-raised as :class:`ConfigError` naming the config
key. This happens before any simulation.

``config_hash`` identifies a job's results: it hashes everything that changes them (the whole
task config except ``job.*``, which holds runtime switches such as resume, threads, progress).
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import re
import typing
from dataclasses import dataclass
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf

from ..optim.base import Budget
from ..optim.registry import config_fields, entry, make_config
from ..sim.attitude_control import AttitudeControlParams
from ..sim.control import ControlParams
from ..sim.cost import CostConfig
from ..sim.layouts import LayoutParams
from ..sim.leader import LeaderParams
from ..sim.plant import VehicleParams
from ..sim.position_control import PositionControlParams
from ..sim.scenarios import ScenarioConfig
from ..sim.settings import SimConfig
from .schema import (  # noqa: F401  (CONF_DIR, GROUPS, check_overrides: the config API in one place)
    CONF_DIR, GROUPS, PSO_GROUP_FIELDS, ConfigError, PipelineConf, check_overrides, schema_child, schema_fields,
)


# --------------------------------------------------------------------------- build


@dataclass(frozen=True)
class JobSpec:
    """The validated module dataclasses of one job."""

    variant: str
    seed: int
    layout: str
    layout_seed: Optional[int]
    layout_overrides: dict
    optimiser: Any  # the variant's config (optim.registry.make_config)
    budget: Budget
    vehicle: VehicleParams
    control: ControlParams
    planner: LeaderParams
    sim: SimConfig
    cost: CostConfig
    scenario_config: ScenarioConfig

    def setup(self):
        """The flight settings as one sim.closed_loop.Setup."""
        from ..sim.closed_loop import Setup

        return Setup(self.vehicle, self.control, self.planner, self.sim, self.cost)

    def scenario(self):
        """Build the layout (may raise RuntimeError for an infeasible override)."""
        from ..sim.layouts import make_layout

        return make_layout(self.layout, seed=self.layout_seed, **self.layout_overrides)

    def training_scenarios(self) -> list:
        """The job's K training scenarios (sim.scenarios.training; K = 1, fixed: the layout itself)."""
        from ..sim.scenarios import training

        return training(self.layout, self.seed, self.scenario_config, self.vehicle, self.layout_seed,
                        self.layout_overrides)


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


def _optimiser_key(msg: str) -> str:
    """The optimisers name bare fields ("w_min must ..."): prefix the config key (pso.* or variant.*)."""
    m = _FIRST_WORD.match(msg)
    if not m:
        return msg
    name = m.group(1)
    if name == "variant":
        return "variant.name" + msg[len("variant"):]
    return f"{'pso' if name in PSO_GROUP_FIELDS else 'variant'}.{msg}"


def _make(key: str, cls, kwargs: dict, build=None):
    _check_lengths(key, cls, kwargs)
    try:
        return (build or cls)(**kwargs)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        if key in ("variant", "pso"):
            msg = _optimiser_key(msg)
        elif cls is LayoutParams:
            msg = msg.replace("LayoutParams.", "layout.")
        if not msg.startswith(tuple(f"{g}." for g in GROUPS)):
            msg = f"{key}: {msg}"
        raise ConfigError(msg) from exc


def _check_unknown(node: dict, cls, path: str = "") -> None:
    """Every key of the composed config must be in the schema (catches ``+key=value`` typos)."""
    names = schema_fields(cls)
    for k, val in node.items():
        where = f"{path}.{k}" if path else k
        if k not in names:
            close = difflib.get_close_matches(k, list(names), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"unknown config key {where!r}{hint}; valid keys under {path or 'the top level'}: "
                              f"{', '.join(names)}")
        child = schema_child(cls, k)
        if child is not None and isinstance(val, dict):
            _check_unknown(val, child, where)


def build(cfg: DictConfig) -> JobSpec:
    """Turn a composed config into validated module dataclasses; ConfigError names the key."""
    c = _plain(cfg)
    c.pop("hydra", None)
    _check_unknown(c, PipelineConf)
    missing = [g for g in ("variant", "layout", "vehicle", "control", "planner", "pso", "sim", "cost", "scenario")
               if g not in c]
    if missing:
        raise ConfigError(f"config lacks group(s) {missing}; compose it from conf/config.yaml")
    v, p = c["variant"], c["pso"]
    budget = _make("pso", Budget, {k: p[k] for k in ("particles", "iterations", "nan_policy", "pruning")})
    variant = v["name"]
    settings = {k: val for k, val in {**v, **p}.items() if k in config_fields(variant)}
    optimiser = _make("variant", entry(variant).config, settings, build=lambda **kw: make_config(variant, **kw))
    _make("pso", Budget, {}, build=lambda: entry(variant).check_budget(optimiser, budget))
    vehicle = _make("vehicle", VehicleParams, _tuples(c["vehicle"]))
    control = ControlParams(
        position=_make("control.position", PositionControlParams, _tuples(c["control"]["position"])),
        attitude=_make("control.attitude", AttitudeControlParams, _tuples(c["control"]["attitude"])))
    planner = _make("planner", LeaderParams, dict(c["planner"]))
    sim = _make("sim", SimConfig, _tuples(c["sim"]))
    cost = _make("cost", CostConfig, dict(c["cost"]))
    scenario_config = _make("scenario", ScenarioConfig, dict(c["scenario"]))
    lay = dict(c["layout"])
    name, layout_seed = lay.pop("name"), lay.pop("seed")
    overrides = {k: val for k, val in _tuples(lay).items() if val is not None}
    params = {k: val for k, val in overrides.items() if k not in ("start", "target")}
    if params:  # validate the overridden LayoutParams now, before any simulation
        from ..sim.layouts import layout_params

        _make("layout", LayoutParams, {**dataclasses.asdict(layout_params(name)), **params})
    seed = c.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
    return JobSpec(variant=optimiser.variant, seed=seed, layout=name, layout_seed=layout_seed,
                   layout_overrides=overrides, optimiser=optimiser, budget=budget, vehicle=vehicle, control=control,
                   planner=planner, sim=sim, cost=cost, scenario_config=scenario_config)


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
