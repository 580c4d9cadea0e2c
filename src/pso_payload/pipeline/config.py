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
import math
import re
import typing
from dataclasses import dataclass
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf

from ..optim.base import Budget
from ..optim.registry import config_fields, entry, make_config
from ..optim.space import SearchSpace
from ..sim.attitude_control import AttitudeControlParams
from ..sim.control import ControlParams
from ..sim.cost import CostConfig
from ..sim.layouts import LayoutParams
from ..sim.leader import LeaderParams
from ..sim.limits import min_flight_time  # noqa: F401  (config.min_flight_time: the name the checks below use)
from ..sim.plant import VehicleParams
from ..sim.position_control import PositionControlParams
from ..sim.scenario_draws import ScenarioConfig
from ..sim.sim_config import SimConfig
from . import memory
from .schema import (  # noqa: F401  (CONF_DIR, GROUPS, check_overrides: the config API in one place)
    BUDGET_FIELDS, CONF_DIR, GROUPS, ConfigError, PipelineConf, check_overrides, schema_child, schema_fields,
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
    space: SearchSpace = SearchSpace()  # the coordinates every optimiser searches, the gain box (optim.*)

    def setup(self):
        """The flight settings as one sim.closed_loop.Setup."""
        from ..sim.closed_loop import Setup

        return Setup(self.vehicle, self.control, self.planner, self.sim, self.cost)

    def scenario(self):
        """Build the layout (may raise RuntimeError for an infeasible override)."""
        from ..sim.layouts import make_layout

        return make_layout(self.layout, seed=self.layout_seed, **self.layout_overrides)

    def training_scenarios(self) -> list:
        """The job's K training scenarios (sim.scenario_draws.training; K = 1, fixed: the layout itself)."""
        from ..sim.scenario_draws import training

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
    """The optimisers name bare fields ("w_min must ..."): prefix the config key (budget.* or variant.*)."""
    m = _FIRST_WORD.match(msg)
    if not m:
        return msg
    name = m.group(1)
    if name == "variant":
        return "variant.name" + msg[len("variant"):]
    return f"{'budget' if name in BUDGET_FIELDS else 'variant'}.{msg}"


def _make(key: str, cls, kwargs: dict, build=None):
    _check_lengths(key, cls, kwargs)
    try:
        return (build or cls)(**kwargs)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        if key in ("variant", "budget"):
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
    missing = [g for g in ("variant", "layout", "vehicle", "control", "planner", "budget", "sim", "cost", "scenario")
               if g not in c]
    if missing:
        raise ConfigError(f"config lacks group(s) {missing}; compose it from conf/config.yaml")
    v = c["variant"]
    budget = _make("budget", Budget, dict(c["budget"]))
    variant = v["name"]
    settings = {k: val for k, val in v.items() if k in config_fields(variant)}
    optimiser = _make("variant", entry(variant).config, settings, build=lambda **kw: make_config(variant, **kw))
    _make("budget", Budget, {}, build=lambda: entry(variant).check_budget(optimiser, budget))
    vehicle = _make("vehicle", VehicleParams, _tuples(c["vehicle"]))
    control = ControlParams(
        position=_make("control.position", PositionControlParams, _tuples(c["control"]["position"])),
        attitude=_make("control.attitude", AttitudeControlParams, _tuples(c["control"]["attitude"])))
    planner = _make("planner", LeaderParams, dict(c["planner"]))
    sim = _make("sim", SimConfig, _tuples(c["sim"]))
    cost = _make("cost", CostConfig, dict(c["cost"]))
    scenario_config = _make("scenario", ScenarioConfig, dict(c["scenario"]))
    space = build_space(c.get("optim"), planner)
    lay = dict(c["layout"])
    name, layout_seed = lay.pop("name"), lay.pop("seed")
    overrides = {k: val for k, val in _tuples(lay).items() if val is not None}
    params = {k: val for k, val in overrides.items() if k not in ("start", "target")}
    if params:  # validate the overridden LayoutParams now, before any simulation
        from ..sim.layouts import layout_params

        _make("layout", LayoutParams, {**dataclasses.asdict(layout_params(name)), **params})
    seed = c.get("seed", 0)
    _check_seed("seed", seed)
    if layout_seed is not None:
        _check_seed("layout.seed", layout_seed)
    spec = JobSpec(variant=optimiser.variant, seed=seed, layout=name, layout_seed=layout_seed,
                   layout_overrides=overrides, optimiser=optimiser, budget=budget, vehicle=vehicle, control=control,
                   planner=planner, sim=sim, cost=cost, scenario_config=scenario_config, space=space)
    check_mission(spec)
    check_cost(spec, (c.get("job") or {}).get("max_flight_steps", MAX_FLIGHT_STEPS))
    try:
        memory.check(budget.particles, budget.iterations, scenario_config.train,
                     (c.get("job") or {}).get("max_memory"))
    except memory.MemoryLimitError as exc:
        raise ConfigError(str(exc)) from None
    return spec


def build_space(node: dict | None, planner: LeaderParams | None = None) -> SearchSpace:
    """optim.* -> SearchSpace over the six gains, then the planner's tuned parameters (``planner.tune``, their
    boxes ``planner.<name>_bounds``, the same ``optim.space``). A config without the node (a job directory
    written before issue 19) searched the six gains themselves on the paper's box: linear on [0.001, 1]."""
    from ..sim.gains import GAIN_BOUNDS, GAIN_NAMES

    if node is None:
        return SearchSpace("linear", *GAIN_BOUNDS, dims=len(GAIN_NAMES))
    node = dict(node)
    kind = node.pop("space", SearchSpace.kind)
    try:
        space = SearchSpace(kind, dims=len(GAIN_NAMES), **node)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"optim.{exc}") from exc
    if planner is None or not planner.tune:
        return space
    lo, hi = planner.tune_bounds
    try:
        return SearchSpace(kind, space.lower + lo, space.upper + hi, dims=len(GAIN_NAMES) + len(lo))
    except ValueError as exc:
        raise ConfigError(f"planner.tune: the box of {list(planner.tune)} (planner.<name>_bounds): {exc}") from exc


# --------------------------------------------------------------------------- checks across groups

SEED_MAX = 2**63 - 1  # numpy's default_rng takes any integer >= 0; the tables store seeds as int64
MAX_FLIGHT_STEPS = 1_000_000_000  # job.max_flight_steps default: ~25 x a paper job (50 x 100 x 8000)


def _check_seed(key: str, seed) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ConfigError(f"{key} must be an integer in [0, 2**63 - 1] (numpy's default_rng takes integers >= 0; "
                          f"the tables store it as int64), got {seed!r}")


def check_mission(spec: JobSpec) -> None:
    """Start and target above the ground and inside the flight volume, apart, reachable within the horizon.

    Frame z down: the ground is z = 0, z > 0 is below it; the payload rests on the ground at z = 0.
    Disturbances are bounded by the vehicle: no controller holds a vehicle against a force above
    its maximum thrust f_max = vehicle.max_thrust_to_weight x total mass x g, or against a torque
    above f_max x vehicle.body_radius.
    """
    from ..sim.layouts import PAPER_START, PAPER_TARGET

    points = {"start": spec.layout_overrides.get("start", PAPER_START),
              "target": spec.layout_overrides.get("target", PAPER_TARGET)}
    sim, lim = spec.sim, spec.sim.position_limit
    for which, p in points.items():
        p = [float(x) for x in p]
        if len(p) != 3 or not all(math.isfinite(x) for x in p):
            raise ConfigError(f"layout.{which} must be 3 finite numbers (x, y, z) [m], got {p}")
        if p[2] > 0:
            raise ConfigError(f"layout.{which} = {p} is below the ground (z down: z = {p[2]:g} m > 0); allowed: "
                              "z <= 0 (the payload rests on the ground at z = 0)")
        if max(map(abs, p)) >= lim:
            raise ConfigError(f"layout.{which} = {p} is outside the flight volume: every |coordinate| must be < "
                              f"sim.position_limit = {lim:g} m (beyond it a flight counts as diverged)")
    start, target = (tuple(float(x) for x in points[k]) for k in ("start", "target"))
    d = math.dist(start, target)
    if d <= sim.settle_radius:
        raise ConfigError(f"layout.start {list(start)} and layout.target {list(target)} are {d:g} m apart; they must "
                          f"be more than sim.settle_radius = {sim.settle_radius:g} m apart (the payload would start "
                          "at the target: nothing to fly)")
    v, a = spec.planner.v_max, spec.planner.a_max
    t_min = min_flight_time(d, v, a)
    if sim.horizon_mode == "scenario":  # horizon_factor >= 1: never shorter than t_min; refused only if <= dt
        try:
            sim.horizon_for(d, v, a)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    elif sim.horizon < t_min:
        raise ConfigError(f"sim.horizon = {sim.horizon:g} s is shorter than the {t_min:.4g} s the leader needs for the "
                          f"{d:.4g} m from layout.start to layout.target at planner.v_max = {v:g} m/s and planner.a_max "
                          f"= {a:g} m/s^2; allowed: sim.horizon >= {t_min:.4g} s (or a nearer target)")
    veh = spec.vehicle
    f_max = veh.max_thrust_to_weight * (veh.m_q + sum(veh.link_masses)) * veh.g
    tau_max = f_max * veh.body_radius
    for key, value, bound, unit, what in (
            ("sim.force_dis", math.hypot(*sim.force_dis), f_max, "N", "the vehicle's maximum thrust f_max = "
             "vehicle.max_thrust_to_weight x total mass x vehicle.g"),
            ("sim.gust_std", sim.gust_std, f_max, "N", "f_max"),
            ("sim.torque_dis", math.hypot(*sim.torque_dis), tau_max, "N m", "f_max x vehicle.body_radius")):
        if value > bound:
            size = "" if key == "sim.gust_std" else " (magnitude)"
            raise ConfigError(f"{key} = {value:g} {unit}{size} exceeds {what} = {bound:.4g} {unit}; allowed: "
                              f"[0, {bound:.4g}] {unit} (no controller holds the vehicle against more)")


def check_cost(spec: JobSpec, limit) -> None:
    """Refuse a job whose estimated particle-steps exceed ``job.max_flight_steps`` (null: no limit).

    Estimate = (budget.particles x budget.iterations + 1 re-flight) x horizon / sim.dt (the layout's horizon,
    sim.horizon_for): an upper bound
    (flights that settle or fail stop early), and the number the kernel's speed is measured in.
    """
    if limit is None:
        return
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
        raise ConfigError(f"job.max_flight_steps must be an integer >= 1 or null (no limit), got {limit!r}")
    from ..sim.layouts import PAPER_START, PAPER_TARGET

    start, target = (spec.layout_overrides.get(k, d) for k, d in (("start", PAPER_START), ("target", PAPER_TARGET)))
    steps = spec.sim.steps_of(spec.sim.horizon_for(math.dist(start, target), spec.planner.v_max, spec.planner.a_max))
    estimate = (spec.budget.evaluations + 1) * steps
    if estimate > limit:
        raise ConfigError(f"estimated {estimate:.3g} flight steps ((budget.particles {spec.budget.particles} x "
                          f"budget.iterations {spec.budget.iterations} + 1) x sim.horizon / sim.dt {steps:.3g}) exceed "
                          f"job.max_flight_steps = {limit:.3g}; set job.max_flight_steps to a larger number (or null) "
                          "to run it anyway")


def resolved_config(cfg: DictConfig) -> dict:
    """The resolved task config without ``job`` and ``hydra``: what the results depend on.

    Stored in summary.json (``config``) so the report compares the settings of the jobs it pools.
    """
    c = _plain(cfg)
    return {k: val for k, val in c.items() if k not in ("job", "hydra")}


def config_hash(cfg: DictConfig) -> str:
    """sha256 (first 16 hex digits) of :func:`resolved_config`."""
    text = json.dumps(resolved_config(cfg), sort_keys=True, separators=(",", ":"), default=str)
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
