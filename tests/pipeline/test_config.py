"""Config layer: every shipped config composes (Hydra compose API), defaults = the module dataclasses,
typos / wrong types / unknown options / non-physical values fail early naming the key, configs are
found from any cwd and from a wheel."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from hydra.errors import HydraException
from omegaconf import OmegaConf

from pso_payload.optim.base import Budget
from pso_payload.optim.pso import PSOConfig
from pso_payload.optim.registry import REGISTRY, VARIANTS
from pso_payload.pipeline import config as C
from pso_payload.pipeline import schema as S
from pso_payload.sim.attitude_control import AttitudeControlParams
from pso_payload.sim.control import ControlParams, paper_printed_control
from pso_payload.sim.layouts import LAYOUTS, LayoutParams
from pso_payload.sim.leader import LeaderParams
from pso_payload.sim.plant import VehicleParams
from pso_payload.sim.position_control import PositionControlParams
from pso_payload.sim.sim_config import SimConfig

CONF = C.CONF_DIR
GROUPS = ("variant", "layout", "vehicle", "control", "planner", "budget", "sim", "experiment")


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def chain(exc: BaseException) -> str:
    """The message of an exception and all its causes (Hydra wraps OmegaConf's)."""
    parts = []
    while exc is not None:
        parts.append(str(exc))
        exc = exc.__cause__
    return "\n".join(parts)


def test_conf_dir_is_shipped_inside_the_package():
    assert CONF.is_dir() and (CONF / "config.yaml").is_file()
    link = Path(C.__file__).parent.parent / "conf"
    assert link.exists()
    for g in GROUPS:
        assert options(g), f"conf/{g}/ has no options"


def test_defaults_are_the_paper_experiment():
    cfg = C.compose()
    spec = C.build(cfg)
    assert (spec.variant, spec.layout, spec.seed) == ("classic", "paper", 0)
    assert spec.budget == Budget(particles=50, iterations=100)  # §IV: 50 x 100
    assert spec.optimiser == PSOConfig(variant="classic")  # §IV: w 0.6, c1 = c2 = 2
    assert spec.sim == SimConfig()
    assert spec.control == ControlParams()
    assert spec.planner == LeaderParams()
    assert spec.vehicle == VehicleParams()  # vehicle/paper.yaml = the paper's values = the defaults
    assert spec.layout_seed is None and spec.layout_overrides == {}
    assert cfg.job.resume is True and cfg.job.record is True


@pytest.mark.parametrize("group", [g for g in GROUPS if g != "experiment"])
def test_every_group_option_composes_and_builds(group):
    for opt in options(group):
        if (group, opt) == ("variant", "ngopt") and importlib.util.find_spec("nevergrad") is None:
            with pytest.raises(C.ConfigError, match=r"pso-payload\[nevergrad\]"):  # the extra is not installed
                C.build(C.compose([f"{group}={opt}"]))
            continue
        spec = C.build(C.compose([f"{group}={opt}"]))
        if group == "variant":
            assert spec.variant == opt and spec.optimiser.variant == opt
        if group == "layout":
            assert spec.layout == opt
            assert spec.scenario().name == opt


def test_group_options_cover_the_code():
    assert set(options("variant")) == set(VARIANTS)
    assert set(options("layout")) == set(LAYOUTS)
    assert {"default", "paper_printed"} <= set(options("control"))
    assert {"default", "printed"} <= set(options("planner"))
    assert {"paper", "quick"} <= set(options("experiment"))


def test_variant_coefficients_are_the_papers():
    classic = C.build(C.compose(["variant=classic"])).optimiser
    assert (classic.w, classic.c1, classic.c2) == (0.6, 2.0, 2.0)
    for v in ("tviw", "sapso"):
        p = C.build(C.compose([f"variant={v}"])).optimiser
        assert (p.w_min, p.w_max) == (0.5, 0.9)
    assert C.build(C.compose(["variant=tviw"])).optimiser.tviw_schedule == "decreasing"


def test_presets_match_the_code():
    assert C.build(C.compose(["control=paper_printed"])).control == paper_printed_control()
    printed = C.build(C.compose(["planner=printed"])).planner
    assert printed == dataclasses.replace(LeaderParams(), damping=0.0, v_max=float("inf"), a_max=float("inf"))


def test_experiments():
    quick = C.build(C.compose(["experiment=quick"]))
    assert quick.budget.evaluations <= 30
    assert quick.sim.dt == 0.01
    paper = C.compose(["experiment=paper"], return_hydra_config=True)
    params = OmegaConf.to_container(paper.hydra.sweeper.params)
    assert set(params["variant"].split(",")) >= {"classic", "tviw", "sapso"}
    assert params["layout"] == "paper" and "seed" in params
    assert str(paper.hydra.mode) == "RunMode.MULTIRUN"
    assert (paper.budget.particles, paper.budget.iterations) == (50, 100)


def test_launcher_configs_compose():
    for opt in options("hydra/launcher"):
        plugin = {"slurm": "hydra_plugins.hydra_submitit_launcher", "ray_local": "hydra_plugins.hydra_ray_launcher",
                  "ray_cluster": "hydra_plugins.hydra_ray_launcher", "joblib": "hydra_plugins.hydra_joblib_launcher"}
        pytest.importorskip(plugin[opt], reason=f"hydra/launcher={opt} needs its extra")
        cfg = C.compose([f"hydra/launcher={opt}"], return_hydra_config=True)
        assert "_target_" in cfg.hydra.launcher
    cfg = C.compose(["hydra/launcher=joblib"], return_hydra_config=True)
    # this project's launcher (a sweep that survives a killed worker), validated against the plugin's schema
    assert cfg.hydra.launcher._target_ == "hydra_plugins.pso_payload_launcher.resilient_joblib.ResilientJoblibLauncher"
    assert cfg.hydra.launcher.n_jobs == -1 and cfg.hydra.launcher.prefer == "processes"


def test_schema_mirrors_the_module_dataclasses():
    names = lambda cls: {f.name for f in dataclasses.fields(cls)}  # noqa: E731
    assert names(S.SimConf) == names(SimConfig)
    assert names(S.VehicleConf) == names(VehicleParams)
    assert names(S.PlannerConf) == names(LeaderParams)
    assert names(S.PositionConf) == names(PositionControlParams)
    assert names(S.AttitudeConf) == names(AttitudeControlParams)
    assert names(S.LayoutConf) == names(LayoutParams) | {"name", "seed", "start", "target"}
    optimisers = set().union(*(names(e.config) for e in REGISTRY.values()))
    assert names(S.BudgetConf) | names(S.VariantConf) == ((optimisers | names(Budget)) - {"variant"}) | {"name"}
    assert C.build(C.compose(["budget.pruning=false"])).budget.pruning is False  # budget.pruning switches pruning


# --------------------------------------------------------------------------- failures


@pytest.mark.parametrize("override, key", [
    ("budget.particlez=3", "budget.particles"),
    ("sim.dtt=0.01", "sim.dt"),
    ("+sim.foo=1", "sim"),
    ("+foo=1", "top level"),
    ("seed.x=1", "seed"),
])
def test_unknown_key_is_refused_before_hydra_with_the_valid_keys(override, key):
    with pytest.raises(C.ConfigError) as e:
        C.check_overrides([override])
    msg = str(e.value)
    assert key in msg
    assert "valid keys" in msg or "not a group of keys" in msg


def test_unknown_key_also_fails_at_compose_and_build():
    with pytest.raises(HydraException) as e:
        C.compose(["budget.particlez=3"])
    assert "particlez" in chain(e.value)
    with pytest.raises(C.ConfigError, match=r"unknown config key 'budget\.foo'.*particles"):
        C.build(C.compose(["+budget.foo=1"]))


@pytest.mark.parametrize("old, new", [("pso.particles=6", "budget.particles"), ("pso.iterations=2", "budget.iterations"),
                                      ("pso.v_max_fraction=0.1", "variant.v_max_fraction"),
                                      ("pso.boundary=reflect", "variant.boundary"), ("pso=default", "budget")])
def test_a_key_of_the_former_pso_group_names_its_new_key(old, new):
    with pytest.raises(C.ConfigError, match=f"the pso group is now budget .*use '{new}'"):
        C.check_overrides([old])


def test_the_swarm_mechanics_are_variant_keys_and_reach_the_pso_config():
    spec = C.build(C.compose(["variant=tviw", "variant.v_max_fraction=0.1", "variant.boundary=reflect"]))
    assert (spec.optimiser.v_max_fraction, spec.optimiser.boundary) == (0.1, "reflect")
    assert C.build(C.compose(["variant=de", "budget.particles=8"])).budget.particles == 8  # every optimiser's budget


def test_overrides_that_are_fine_pass_the_precheck():
    C.check_overrides(["-m", "variant=classic,tviw", "seed=0,1", "layout=paper", "budget.particles=5",
                       "hydra/launcher=joblib", "hydra.sweep.dir=x", "experiment=quick", "sim.dt=0.01",
                       "~job.threads", "+experiment=paper"])


@pytest.mark.parametrize("override, expected", [
    ("sim.dt=abc", ["sim.dt", "Float"]),
    ("budget.particles=many", ["budget.particles", "Integer"]),
    ("layout.n_static=1.5", ["layout.n_static"]),
    ("variant.name=foo", ["variant.name", "classic, tviw, sapso, de"]),
    ("variant.boundary=wall", ["variant.boundary", "clip, reflect, random"]),
    ("sim.disturbance=storm", ["sim.disturbance", "none, constant, gusts"]),
])
def test_wrong_type_or_choice_fails_at_compose_naming_key_and_allowed(override, expected):
    with pytest.raises(HydraException) as e:
        C.compose([override])
    msg = chain(e.value)
    for text in expected:
        assert text in msg


def test_unknown_group_option_lists_the_available_ones():
    with pytest.raises(HydraException) as e:
        C.compose(["variant=foo"])
    msg = chain(e.value)
    assert "variant/foo" in msg
    for v in VARIANTS:
        assert v in msg


@pytest.mark.parametrize("override, key", [
    ("sim.dt=0.5", "sim.dt"),
    ("sim.horizon=-1", "sim.horizon"),
    ("budget.particles=0", "budget.particles"),
    ("budget.iterations=-2", "budget.iterations"),
    ("variant.w=2", "variant.w"),
    ("vehicle.m_q=-1", "vehicle.m_q"),
    ("vehicle.link_lengths=[0.25,0.25]", "vehicle.link_masses"),
    ("planner.rho0=0", "planner.rho0"),
    ("planner.n_exp=3", "planner.n_exp"),
    ("control.position.lam=[1,2]", "control.position.lam"),
    ("control.attitude.kp=[0,1,1]", "control.attitude.kp"),
    ("layout.n_static=-1", "layout.n_static"),
    ("layout.box_fraction=2", "layout.box_fraction"),
    ("seed=-1", "seed"),
    ("sim.force_dis=[1,2]", "sim.force_dis"),
])
def test_non_physical_values_fail_in_build_naming_the_key(override, key):
    cfg = C.compose([override])
    with pytest.raises(C.ConfigError) as e:
        C.build(cfg)
    assert key in str(e.value)


def test_de_needs_five_particles():
    with pytest.raises(C.ConfigError, match="budget.particles"):
        C.build(C.compose(["variant=de", "budget.particles=3"]))


# --------------------------------------------------------------------------- hash


def test_config_hash_identifies_results():
    h = C.config_hash(C.compose())
    assert h == C.config_hash(C.compose()) and len(h) == 16
    assert C.config_hash(C.compose(["sim.dt=0.005"])) != h
    assert C.config_hash(C.compose(["seed=1"])) != h
    assert C.config_hash(C.compose(["variant=tviw"])) != h
    # runtime switches do not change results, so not the hash either
    assert C.config_hash(C.compose(["job.resume=false", "job.threads=1", "job.progress=false"])) == h
    # a value set to what it already was gives the same hash
    assert C.config_hash(C.compose(["budget.particles=50"])) == h


# --------------------------------------------------------------------------- CLI, any cwd, wheel


def run_cli(args, cwd, env=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "pso_payload.run", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


def test_cli_refuses_a_typo_with_exit_code_2(tmp_path):
    p = run_cli(["budget.particlez=3"], tmp_path)
    assert p.returncode == 2
    assert "budget.particles" in p.stderr and "valid keys" in p.stderr
    assert not (tmp_path / "outputs").exists()


def test_cli_finds_configs_from_any_cwd(tmp_path):
    p = run_cli(["--cfg", "job", "variant=sapso", "experiment=quick"], tmp_path)
    assert p.returncode == 0, p.stderr
    cfg = OmegaConf.create(p.stdout)
    assert cfg.variant.name == "sapso" and cfg.budget.particles == 6


def test_wheel_ships_the_configs(tmp_path):
    """Build a wheel, unpack it as a site dir first on sys.path, compose from an unrelated cwd."""
    root = Path(__file__).resolve().parents[2]
    src = tmp_path / "src_copy"  # build from a copy: pip builds in-tree and the tree is shared
    shutil.copytree(root / "src", src / "src", symlinks=True,
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    shutil.copytree(root / "conf", src / "conf")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (root / name).exists():
            shutil.copy(root / name, src / name)
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"),
                            str(src)], capture_output=True, text=True, timeout=300)
    if build.returncode != 0:
        pytest.skip(f"cannot build a wheel here (build backend unavailable): {build.stderr[-300:]}")
    wheel = next((tmp_path / "dist").glob("pso_payload-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        shipped = {n for n in names if n.startswith("pso_payload/conf/")}
        z.extractall(tmp_path / "site")
    expected = {f"pso_payload/conf/{p.relative_to(CONF).as_posix()}" for p in CONF.rglob("*.yaml")}
    assert expected and expected <= shipped
    assert not (tmp_path / "site" / "pso_payload" / "conf").is_symlink()
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "site")}
    work = tmp_path / "elsewhere"
    work.mkdir()
    probe = subprocess.run([sys.executable, "-c", "import pso_payload.pipeline.config as c; print(c.CONF_DIR)"], cwd=work,
                           env=env, capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0 and probe.stdout.strip().startswith(str(tmp_path / "site")), probe.stdout
    p = run_cli(["--cfg", "job", "variant=tviw", "layout=dense"], work, env=env)
    assert p.returncode == 0, p.stderr
    cfg = OmegaConf.create(p.stdout)
    assert cfg.variant.name == "tviw" and cfg.layout.name == "dense"
    p = run_cli(["--info", "searchpath"], work, env=env)
    assert str(tmp_path / "site" / "pso_payload" / "conf") in p.stdout


def test_the_default_sweeper_is_hydras_basic_sweeper_without_its_second_composition():
    """conf/hydra/sweeper/planned.yaml (the default): run.plan has composed every job of a basic sweep, so the
    sweeper does not compose each again before launch; ``hydra/sweeper=basic`` is Hydra's own, and both expand a
    sweep the same way (plan expands it with BasicSweeper.split_arguments)."""
    from hydra.utils import get_class

    sweeper = C.compose(["experiment=paper"], return_hydra_config=True).hydra.sweeper
    own = C.compose(["experiment=paper", "hydra/sweeper=basic"], return_hydra_config=True).hydra.sweeper
    assert sweeper._target_ == "hydra_plugins.pso_payload_launcher.planned_sweeper.PlannedBasicSweeper"
    assert own._target_ == "hydra._internal.core_plugins.basic_sweeper.BasicSweeper" and own.params == sweeper.params
    assert set(sweeper.params.variant.split(",")) >= {"classic", "tviw", "sapso"}  # the experiment's sweep is kept
    # Hydra's plugin scan imports plugin modules again (new class objects): the classes as Hydra resolves them now
    planned_cls, basic_cls = get_class(sweeper._target_), get_class(own._target_)
    assert basic_cls in planned_cls.__mro__

    class NoLoader:  # any composition needs the config loader
        def __getattr__(self, name):
            raise AssertionError(f"the sweeper composed a job again ({name})")

    for cls, composes in ((planned_cls, False), (basic_cls, True)):
        s = cls(max_batch_size=None)
        s.config_loader, s.config, s.hydra_context = NoLoader(), sweeper, None
        if composes:
            with pytest.raises(AssertionError, match="composed a job again"):
                s.validate_batch_is_legal([["seed=0"], ["seed=1"]])
        else:
            s.validate_batch_is_legal([["seed=0"], ["seed=1"]])
