# The quick study (smoke run): `python -m pso_payload.study quick` (= `python pipelines/quick.py`).
# experiment=quick (6 particles x 3 iterations per job), every variant of the paper pipeline but the
# slow baselines, seeds 0 .. seeds-1, then `python -m pso_payload.report <sweep> --out <out>`.
# Every key but sweeps/report is a parameter: --set seeds=3, --set workers=1, ...
description: the paper pipeline at a tiny budget (a smoke test)
experiment: quick
variants: [classic, tviw, sapso, de]
seeds: 2  # seeds 0 .. N-1
launcher: joblib  # hydra/launcher option
workers: 2  # hydra.launcher.n_jobs (joblib only)
record: true  # job.record: write recording.rrd
overrides: []  # further Hydra overrides for every sweep
sweep_dir: multirun/quick
out: multirun/quick/report  # scratch; --set out=reports/quick (pipelines/quick.py --update) rebuilds the committed report
sweeps:
  - name: quick
    dir: ${sweep_dir}
    overrides: ["experiment=${experiment}"]
    grid:
      variant: ${variants}
      seed: ${study.range:${seeds}}
report:
  module: pso_payload.report
  args: ["{inputs}"]
  options: {--out: "${out}"}
