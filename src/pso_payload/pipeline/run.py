"""Entry point of the Hydra pipeline: ``python -m pso_payload.run [overrides] [-m]``.

One job by default (the paper experiment: classic PSO, paper layout, seed 0, 50 x 100);
``-m variant=classic,tviw,sapso seed=0,1,2 layout=paper,dense`` sweeps the product, and
``experiment=paper`` runs the paper's sweep from config. Launchers: ``hydra/launcher=joblib``
(local processes), ``ray`` / ``ray_local`` (extra ``[ray]``), ``slurm`` / ``submitit_local``
(extra ``[slurm]``). See docs/pipeline.md.

Before Hydra starts anything (so before any directory exists), :func:`plan` checks the keys,
expands the sweep the way Hydra's basic sweeper does, composes every job and builds its
validated spec (``config.build``); every problem is printed on stderr and the command exits 2.
After Hydra returns, the main process prints the summary of the run or sweep from the jobs'
job directories (``pipeline/console.py``) and exits 1 when a job failed or was not run.

The job itself (``pipeline/job.py``, with numba kernels, pandas and rerun) is imported only when
a job runs: ``--help``, ``--cfg`` and config errors do not pay for it.
"""

from __future__ import annotations

import copy
import re
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import hydra

from . import console as sm
from .config import CONF_DIR, ConfigError, build, check_overrides, config_hash

CONFIG_NAME = "config"
# Hydra's flags that print something and run no job
INFO_FLAGS = ("help", "hydra_help", "version", "cfg", "info", "shell_completion", "experimental_rerun")


def task(cfg):
    """Hydra task function: one job (pipeline/job.py, imported here, in the process that runs the job)."""
    from .job import task as run_task

    return run_task(cfg)


hydra_main = hydra.main(config_path=str(CONF_DIR), config_name=CONFIG_NAME, version_base="1.3")(task)


# --------------------------------------------------------------------------- pre-flight


@dataclass(frozen=True)
class Plan:
    """Every job of the command, validated: ``jobs[i]`` its overrides, ``names[i]`` the swept values,
    ``subdirs[i]`` its directory under the sweep directory ("" for a single run, None if unknown),
    ``hashes[i]`` its config hash (``config.config_hash``: what resume and the studies' reuse compare)."""

    mode: str  # "run" | "multirun"
    jobs: list[list[str]]
    names: list[str]
    subdirs: list[str | None]
    hashes: list[str]


def parse_args(argv: list[str]):
    """Hydra's own command-line parser (the same flags and overrides Hydra sees)."""
    from hydra._internal.utils import get_args_parser

    return get_args_parser().parse_args(argv)


def describe(exc: BaseException) -> str:
    """Hydra's / OmegaConf's error chain as one message (without the config search path dump)."""
    from hydra.errors import OverrideParseException

    parts: list[str] = []
    if isinstance(exc, OverrideParseException):
        parts.append(f"cannot parse the override {exc.override!r}")
    while exc is not None:
        text = str(exc).split("\nConfig search path")[0]
        text = re.sub(r":\s*\n((?:\t[^\n]*(?:\n|$))+)", lambda m: ": " + ", ".join(m.group(1).split()), text)
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()
                 and not ln.strip().startswith(("reference_type=", "object_type=", "See https://hydra.cc"))]
        msg = "; ".join(lines)
        if msg and not any(msg in p for p in parts):
            parts.append(msg)
        exc = exc.__cause__
    return ": ".join(parts) if parts else "invalid configuration"


def _config_dir(args) -> str:
    if args.config_path:
        p = Path(args.config_path)
        return str(p if p.is_absolute() else Path(__file__).resolve().parent / p)
    return str(CONF_DIR)


def plan(args) -> Plan:
    """Expand the command into its jobs and validate each; ConfigError lists every invalid job."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.types import RunMode
    from omegaconf import open_dict, read_write

    overrides = list(args.overrides)
    if args.config_dir:
        overrides.append(f"hydra.searchpath=[file://{Path(args.config_dir).resolve()}]")
    config_name = args.config_name or CONFIG_NAME
    with initialize_config_dir(config_dir=_config_dir(args), version_base="1.3", job_name="pso_payload"):
        h = GlobalHydra.instance().hydra
        try:
            master = h.compose_config(config_name, overrides, run_mode=RunMode.MULTIRUN,
                                      validate_sweep_overrides=False)
        except Exception as exc:  # noqa: BLE001 (Hydra and OmegaConf raise many types)
            raise ConfigError(describe(exc)) from None
        multirun = bool(args.multirun) or master.hydra.mode == RunMode.MULTIRUN
        parser = OverridesParser.create()
        known_dirs = True  # the sweeper's job list is known here (basic sweeper, or a single run)
        if not multirun:
            jobs, swept = [overrides], set()
        else:
            sweeper = master.hydra.sweeper
            params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
            parsed = parser.parse_overrides(params + list(master.hydra.overrides.task))
            swept = {o.get_key_element() for o in parsed if o.is_sweep_override()}
            if str(sweeper.get("_target_", "")).endswith("BasicSweeper"):
                from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

                try:
                    expanded = BasicSweeper.split_arguments(parsed, None)[0]
                except Exception as exc:  # noqa: BLE001
                    raise ConfigError(describe(exc)) from None
            else:  # another sweeper chooses its jobs itself: validate the fixed part only
                expanded = [[o.input_line for o in parsed if not o.is_sweep_override()]]
                known_dirs = False
            jobs = [list(master.hydra.overrides.hydra) + j for j in expanded]
        names, subdirs, hashes, errors = [], [], [], []
        for job in jobs:
            keyed = {o.get_key_element(): o.input_line for o in parser.parse_overrides(job)}
            names.append(",".join(sorted(v for k, v in keyed.items() if k in swept)) or "the run")
            try:
                cfg = h.compose_config(config_name, job, run_mode=RunMode.RUN)
                task_cfg = copy.deepcopy(cfg)  # what the task function gets (as hydra.core.utils.run_job)
                with read_write(task_cfg), open_dict(task_cfg):
                    del task_cfg["hydra"]
                build(task_cfg)
                hashes.append(config_hash(task_cfg))
            except ConfigError as exc:
                errors.append((names[-1], str(exc)))
                subdirs.append(None)
                continue
            except Exception as exc:  # noqa: BLE001
                errors.append((names[-1], describe(exc)))
                subdirs.append(None)
                continue
            try:
                subdirs.append((str(cfg.hydra.sweep.subdir) if multirun else "") if known_dirs else None)
            except Exception:  # noqa: BLE001 (a subdir using values the launcher sets: found by scanning)
                subdirs.append(None)
    if errors:
        raise ConfigError(_errors_text(errors, len(jobs)))
    return Plan("multirun" if multirun else "run", jobs, names, subdirs, hashes)


def _errors_text(errors: list[tuple[str, str]], n_jobs: int) -> str:
    by_msg: dict[str, list[str]] = {}
    for name, msg in errors:
        by_msg.setdefault(msg, []).append(name)
    if len(by_msg) == 1 and (n_jobs == 1 or len(errors) == n_jobs):
        msg = next(iter(by_msg))
        return msg + (f" (every job of the sweep, {n_jobs})" if n_jobs > 1 else "")
    lines = [f"{len(errors)} of {n_jobs} job(s) are invalid:"]
    lines += [f"  {', '.join(names)}: {msg}" for msg, names in by_msg.items()]
    return "\n".join(lines)


# --------------------------------------------------------------------------- --help


def app_config_groups(conf_dir: Path = CONF_DIR) -> str:
    """Hydra's ``$APP_CONFIG_GROUPS`` ("group: option, option" per line, sorted) from the config directory."""
    groups = {}
    for f in conf_dir.rglob("*.yaml"):
        group = f.parent.relative_to(conf_dir).as_posix()
        if group != "." and group.split("/")[0] != "hydra":
            groups.setdefault(group, []).append(f.stem)
    return "".join(f"{g}: {', '.join(sorted(o))}\n" for g, o in sorted(groups.items()))


def help_text(args) -> str | None:
    """The ``--help`` text from the ``hydra/help`` template, as Hydra renders it but without Hydra's scan of every
    config group (a deep copy of the config store per group: seconds). None when the template needs more than
    ``$APP_CONFIG_GROUPS`` and ``$CONFIG`` (then Hydra renders it) or a config directory is added."""
    import string

    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    if args.config_dir or args.config_path:
        return None
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="pso_payload"):
            cfg = GlobalHydra.instance().hydra.compose_config(args.config_name or CONFIG_NAME, list(args.overrides),
                                                              run_mode=RunMode.RUN)
    except Exception:  # noqa: BLE001 (Hydra reports it its own way)
        return None
    template = string.Template(cfg.hydra.help.template)
    used = {m.group("named") or m.group("braced") for m in template.pattern.finditer(template.template)} - {None}
    if not used <= {"APP_CONFIG_GROUPS", "CONFIG"}:
        return None
    task = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    return template.substitute(APP_CONFIG_GROUPS=app_config_groups(),
                               CONFIG=OmegaConf.to_yaml(task, resolve=args.resolve) if "CONFIG" in used else "")


# --------------------------------------------------------------------------- the command


def _fail(exc: ConfigError) -> None:
    print(f"pso_payload.run: config error: {exc}", file=sys.stderr)
    print("pso_payload.run: nothing was run or written (fix the value(s); `--help` lists the groups and keys)",
          file=sys.stderr)
    raise SystemExit(2)


class Terminated:
    """SIGTERM handler of the driver: handled like Ctrl-C (KeyboardInterrupt: the launcher stops its workers, the
    interrupted jobs stay incomplete, the summary is printed), then exit 143 (128 + SIGTERM) instead of 130."""

    def __init__(self) -> None:
        self.received = False

    def __call__(self, signum, frame) -> None:
        from .lifetime import TerminationRequested, request_termination

        self.received = True
        request_termination()  # if the exception below lands in a C callback and is dropped, the job raises it again
        raise TerminationRequested  # a KeyboardInterrupt, but not one that makes Python exit by SIGINT (lifetime.py)


def main() -> None:
    """``python -m pso_payload.run``: pre-flight, Hydra, then the summary and the exit status."""
    import warnings

    # the joblib launcher's file shadows the plugin's schema of the same name on purpose (conf/hydra/launcher/joblib.yaml)
    warnings.filterwarnings("ignore", message=r"\s*'hydra/launcher/joblib' is validated against ConfigStore schema")
    argv = sys.argv[1:]
    try:
        check_overrides(argv)
        args = parse_args(argv)
        the_plan = None if any(getattr(args, f, None) for f in INFO_FLAGS) else plan(args)
    except ConfigError as exc:
        _fail(exc)
    if the_plan is None:
        text = help_text(args) if args.help and not args.hydra_help else None
        if text is not None:
            print(text)
            return
        hydra_main()
        return
    sm.forget()
    since = time.time() - 1.0  # file mtimes have coarse resolution on some file systems
    code: int | str | None = 0
    term = Terminated()
    old = signal.signal(signal.SIGTERM, term)
    try:
        hydra_main()
    except SystemExit as exc:
        code = exc.code
    except KeyboardInterrupt:
        code = 143 if term.received else 130
        print(f"\npso_payload.run: {'terminated (SIGTERM)' if term.received else 'interrupted'}", file=sys.stderr)
    finally:
        signal.signal(signal.SIGTERM, old)
    code = code if isinstance(code, int) else (0 if code is None else 1)
    where = sm.started()
    if where:
        rows = sm.job_rows(where["directory"], the_plan.subdirs if where["mode"] == the_plan.mode else None, since)
        print(sm.render(rows, where["directory"], where["mode"]), flush=True)
        line = sm.failure_line(rows)
        if line:
            print(line, file=sys.stderr, flush=True)
            code = code or 1
    raise SystemExit(code)


if __name__ == "__main__":
    main()
