"""The basic sweeper without its second composition of every job (``hydra/sweeper=planned``, the default of
conf/config.yaml; conf/hydra/sweeper/planned.yaml).

``python -m pso_payload.run`` composes, builds and hashes every job of a basic sweep before Hydra starts
(pipeline/run.plan: one bad job stops the sweep before anything runs or is written). Hydra's BasicSweeper then
composes each job once more in the driver before it launches any (``validate_batch_is_legal``; Hydra's own
comment: "can be a bit slow for large jobs"): ~0.2 s a job, so the workers of a 300-job study idled for about a
minute. :class:`PlannedBasicSweeper` skips that repetition; everything else is Hydra's BasicSweeper, and
``hydra/sweeper=basic`` selects Hydra's own.
"""

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper


class PlannedBasicSweeper(BasicSweeper):
    """Hydra's BasicSweeper whose jobs were composed and validated by pipeline/run.plan (module docstring)."""

    def validate_batch_is_legal(self, batch) -> None:
        """Nothing to repeat: pipeline/run.plan composed every job of the sweep before Hydra started."""
