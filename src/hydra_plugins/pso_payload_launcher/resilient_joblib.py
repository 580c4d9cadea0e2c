"""The joblib launcher (``hydra/launcher=joblib``, conf/hydra/launcher/joblib.yaml), made to survive a worker that dies mid-job (issue 24.6).

Hydra's joblib launcher runs every job of a sweep in one ``joblib.Parallel`` call on loky workers; when a
worker is killed (``kill -9``, the out-of-memory killer), loky raises ``TerminatedWorkerError`` and the whole
sweep aborts, losing every job in flight. :class:`ResilientJoblibLauncher` catches it and goes on:

1. the jobs of the call that finished (their directory holds a summary written since the sweep started:
   complete or failed) are done;
2. each job that was in flight (its directory was created but holds no such summary) runs again **alone**;
   one that kills its worker again is the culprit: its summary records it as failed ("its worker process
   died ..."), the others complete normally;
3. the jobs not yet started run in parallel again, and so on until none is left.

A job that completes is never run twice (nor skipped by resume: only unfinished jobs are resubmitted), so
the sweep's results are those of an uninterrupted sweep. Each worker arms the driver watch as it starts (loky's
``initializer``: pipeline/lifetime.watch_parent), so a worker ends with a killed driver also while it is still
starting or idle between jobs, not only inside a job (issue 24.7). Everything else (config, logging, workers, the
``execute_job`` each worker calls) is the plugin's own.
"""


import logging
import time
import warnings
from pathlib import Path
from typing import Sequence

from hydra.core.utils import JobReturn
from hydra_plugins.hydra_joblib_launcher import _core
from hydra_plugins.hydra_joblib_launcher.joblib_launcher import JoblibLauncher
from joblib import Parallel, delayed
from joblib.externals.loky.process_executor import TerminatedWorkerError
from omegaconf import open_dict

from pso_payload.pipeline import lifetime
from pso_payload.pipeline.jobdir import SUMMARY

log = logging.getLogger(__name__)
LOST = ("its worker process died while running it (killed, e.g. by the out-of-memory killer or kill -9) and died "
        "again when the job was run alone; the other jobs of the sweep went on")


# conf/hydra/launcher/joblib.yaml selects this launcher under the plugin's name, so Hydra validates it against the
# plugin's schema of that name (wanted) and warns that such matching is deprecated, in the driver and in every
# worker: that one warning is silenced (pipeline/run.py in the driver, execute_job below in the workers).
SCHEMA_WARNING = r"\s*'hydra/launcher/joblib' is validated against ConfigStore schema"


def quiet_schema_warning() -> None:
    warnings.filterwarnings("ignore", message=SCHEMA_WARNING)


def execute_job(*args):
    """The plugin's execute_job in a worker, without the schema-matching warning."""
    quiet_schema_warning()
    return _core.execute_job(*args)


class ResilientJoblibLauncher(JoblibLauncher):
    """Hydra's JoblibLauncher whose sweep goes on past a killed worker (module docstring)."""

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        _core.setup_globals()
        assert self.config is not None and self.task_function is not None and self.hydra_context is not None
        _core.configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        cfg = dict(self.joblib)
        cfg["backend"] = "loky"
        _core.process_joblib_cfg(cfg)
        log.info("Joblib.Parallel(%s) is launching %d jobs", ",".join(f"{k}={v}" for k, v in cfg.items()),
                 len(job_overrides))
        cfg["initializer"] = lifetime.watch_parent  # each worker ends with the driver from its start on
        started = time.time() - 1.0  # file mtimes have a coarse resolution on some file systems
        runs: dict[int, JobReturn] = {}
        pending = list(range(len(job_overrides)))
        alone = {**cfg, "n_jobs": 2}  # one task on loky (n_jobs=1 would run it in this process, the driver)
        while pending:
            try:
                self._run(cfg, pending, job_overrides, initial_job_idx, runs)
                break
            except TerminatedWorkerError as exc:
                log.error("a joblib worker died (%s); the sweep goes on", str(exc).splitlines()[0][:200])
            done = [i for i in pending if i in runs or self._finished(job_overrides[i], started)]
            suspects = [i for i in pending if i not in done and self._job_dir(job_overrides[i]).exists()]
            pending = [i for i in pending if i not in done and i not in suspects]
            for i in suspects:  # alone, so a worker that dies now died of this job
                try:
                    self._run(alone, [i], job_overrides, initial_job_idx, runs)
                except TerminatedWorkerError:
                    self._record_lost(job_overrides[i])
        return [runs[i] for i in sorted(runs)]

    def _run(self, cfg: dict, indices: list[int], job_overrides, initial_job_idx: int, runs: dict) -> None:
        state = _core.Singleton.get_state()
        out = Parallel(**cfg, return_as="generator")(
            delayed(execute_job)(initial_job_idx + i, job_overrides[i], self.hydra_context, self.config,
                                       self.task_function, state) for i in indices)
        for i, ret in zip(indices, out):  # in order, as each finishes: what finished before a worker died is kept
            runs[i] = ret

    def _sweep_config(self, overrides):
        return self.hydra_context.config_loader.load_sweep_config(self.config, list(overrides))

    def _job_dir(self, overrides) -> Path:
        c = self._sweep_config(overrides)
        return Path(str(c.hydra.sweep.dir)) / str(c.hydra.sweep.subdir)

    def _finished(self, overrides, since: float) -> bool:
        s = self._job_dir(overrides) / SUMMARY
        return s.is_file() and s.stat().st_mtime >= since

    def _record_lost(self, overrides) -> None:
        from pso_payload.pipeline.job import record_lost_worker

        c = self._sweep_config(overrides)
        with open_dict(c):
            task = {k: v for k, v in c.items() if k != "hydra"}
        d = Path(str(c.hydra.sweep.dir)) / str(c.hydra.sweep.subdir)
        log.error("job %s: %s", d.name, LOST)
        record_lost_worker(task, d, LOST)
