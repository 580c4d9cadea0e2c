"""``python -m pso_payload.study NAME [--set KEY=VALUE ...] [--reuse DIR ...] [--dry-run] [--skip-sweep] [--show]``."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from . import execute, spec


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.study",
                                 description="Run a study: the Hydra sweeps of conf/study/NAME.yaml, then its report. "
                                             "Resumable (complete jobs of the same config are skipped); the plan "
                                             "and its cost are printed first.")
    ap.add_argument("name", choices=spec.names(), help="the study (conf/study/NAME.yaml)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                    help="a study parameter (repeatable; YAML value, a,b for a list), e.g. --set seeds=2 "
                         "--set layouts=paper,static; --show lists them")
    ap.add_argument("--reuse", action="append", default=[], metavar="SWEEP_DIR",
                    help="a sweep directory whose complete jobs of identical config hash are read instead of run "
                         "again (repeatable)")
    ap.add_argument("--skip-sweep", action="store_true", help="no sweep: only evaluate (if the study does) and report")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    ap.add_argument("--show", action="store_true", help="print the study config with the --set values, run nothing")
    ap.add_argument("--root", type=Path, default=None, help="directory the study's relative paths are relative to and "
                    "its stages run in (default: the current directory)")
    return ap


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    a = parser().parse_args(argv)
    if a.show:
        try:
            from omegaconf import OmegaConf

            print(OmegaConf.to_yaml(spec.load_config(a.name, a.settings)), end="")
            return 0
        except spec.StudyError as exc:
            return _error(exc)
    return script(a.name, a.root, a.settings, " ".join(["python -m pso_payload.study", *map(shlex.quote, argv)]),
                  a.reuse, a.skip_sweep, a.dry_run)


def script(name: str, root, settings, command: str, reuse=(), skip_sweep: bool = False, dry_run: bool = False) -> int:
    """Run study ``name`` with ``settings`` (``KEY=VALUE`` strings or (key, value) pairs; pipelines/*.py map
    their flags onto them); ``command`` is the command line a report records. Exit 2 on a config error."""
    try:
        return execute.run(spec.load(name, settings, root), command, reuse, skip_sweep, dry_run)
    except spec.StudyError as exc:
        return _error(exc)


def _error(exc: Exception) -> int:
    print(f"pso_payload.study: error: {exc}", file=sys.stderr)
    print("pso_payload.study: nothing was run or written", file=sys.stderr)
    return 2
