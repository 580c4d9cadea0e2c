"""Hydra integration that keeps one bad job directory from aborting a sweep, and marks the driver.

Hydra prepares a job directory *before* it calls the task function: it opens the job log
(``hydra.job_logging``) and writes ``.hydra/``. An exception there (a read-only or full job
directory: "Unable to configure handler 'file'") escapes the launcher and ends the whole sweep.
So (conf/config.yaml):

* the job log's file handler is :class:`JobFileHandler`: if the log file cannot be opened or
  written it says so once on stderr and the job logs to the console only;
* ``hydra.output_subdir`` is null and the job writes ``.hydra/`` itself (:func:`save_hydra_files`,
  same three files, same content), where a failure is recorded like any other job failure;
* :class:`DriverMark` (``hydra.callbacks``) marks the sweep's driver process in the environment
  before any job is launched, so worker processes end with it, and starts the reaper that ends
  what a killed driver leaves behind (lifetime.py).
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

from . import lifetime
from .jobdir import HYDRA_DIR, HYDRA_FILES
from .jobfiles import atomic_path


class JobFileHandler(logging.FileHandler):
    """``logging.FileHandler`` that never fails a job: an unwritable log file is reported once, then skipped."""

    def __init__(self, filename, mode: str = "a", encoding: str | None = None, delay: bool = False,
                 errors: str | None = None):
        self.unavailable: str | None = None
        try:
            super().__init__(filename, mode, encoding, delay, errors)
        except OSError as exc:
            super().__init__(filename, mode, encoding, True, errors)  # delay: do not open it again
            self._give_up(exc)

    def _give_up(self, exc: BaseException) -> None:
        self.unavailable = f"{type(exc).__name__}: {exc}"
        sys.stderr.write(f"pso_payload: cannot write the job log {self.baseFilename} ({self.unavailable}); "
                         "this job logs to the console only\n")

    def emit(self, record: logging.LogRecord) -> None:
        if self.unavailable is None:
            super().emit(record)

    def handleError(self, record: logging.LogRecord) -> None:  # noqa: N802 (logging's name)
        exc = sys.exc_info()[1]
        if isinstance(exc, OSError) and self.unavailable is None:
            self._give_up(exc)  # e.g. the disk filled up: one line, not a traceback per record
        elif self.unavailable is None:
            super().handleError(record)


def save_hydra_files(out_dir: str | os.PathLike, task_cfg: Any) -> None:
    """Write ``.hydra/config.yaml``, ``hydra.yaml``, ``overrides.yaml`` (what Hydra writes), atomically."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    hydra_cfg = HydraConfig.instance().cfg  # {"hydra": ...}
    d = Path(out_dir) / HYDRA_DIR
    d.mkdir(parents=True, exist_ok=True)
    for name, node in zip(HYDRA_FILES, (task_cfg, hydra_cfg, hydra_cfg.hydra.overrides.task)):
        with atomic_path(d / name) as tmp:
            tmp.write_text(OmegaConf.to_yaml(node), encoding="utf-8")


class DriverMark(Callback):
    """``hydra.callbacks``: mark the process that launches the jobs (lifetime.mark_driver)."""

    def on_run_start(self, config: Any, **kwargs: Any) -> None:
        lifetime.mark_driver()

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        lifetime.mark_driver()
        lifetime.start_reaper()  # ends what the driver leaves if it is killed (a local Ray cluster)
