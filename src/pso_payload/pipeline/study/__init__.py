"""Studies: a grid of Hydra sweeps plus their report, declared in ``conf/study/<name>.yaml``.

``python -m pso_payload.study NAME [--set KEY=VALUE ...] [--reuse DIR ...] [--dry-run] [--skip-sweep]``
(``pipelines/*.py`` map their flags onto it). The modules, in the order a study runs:

* :mod:`.spec`: load a study config (its parameters with ``--set`` values) and expand its grids
  into jobs, the budget split (``Entry.budget_prefix``) and the NGOpt filter, then into sweeps;
* :mod:`.cost`: what the planned jobs cost in closed-loop flights (printed first; ``--dry-run``);
* :mod:`.reuse`: the pre-flight of every sweep and the jobs of identical config hash found in other
  sweeps (read, not run again), both from ``run.plan``;
* :mod:`.execute`: the one subprocess wrapper, the sweeps (``python -m pso_payload.run -m ...``), the
  held-out evaluation step and the report CLI (``report.module`` of the study file).
"""
