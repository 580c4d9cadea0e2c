# pso-payload pipeline: `python -m pso_payload.run` = the paper experiment (classic PSO, paper
# layout, seed 0, 50 particles x 100 iterations). Every group file is merged into the typed
# schema `pso_payload_schema` (src/pso_payload/pipeline/schema.py): unknown keys and wrong types fail.
defaults:
  - pso_payload_schema
  - variant: classic
  - layout: paper
  - vehicle: paper
  - control: default
  - planner: default
  - budget: default
  - optim: default
  - sim: default
  - cost: delivery
  - scenario: single
  - _self_
  - experiment: null  # after _self_: an experiment may override anything, hydra.* included
  - override hydra/help: pso_payload  # `--help`: conf/hydra/help/pso_payload.yaml
  - override hydra/sweeper: planned  # Hydra's basic sweeper, each job composed once before launch, not twice

seed: 0  # optimiser seed; the obstacle field is fixed per layout (layout.seed)

job:
  resume: true  # skip a job whose complete outputs exist for the same config hash
  record: true  # write recording.rrd (rerun)
  threads: null  # numba threads per job; null = NUMBA_NUM_THREADS / OMP_NUM_THREADS / SLURM_CPUS_PER_TASK / all cores
  progress: true  # tqdm bar over PSO iterations (terminal only)
  journal: true  # journal.bin: a killed job, run again, replays its journalled iterations bit for bit and flies only the rest
  max_flight_steps: 1000000000  # refuse a job estimated above this many particle-steps; null = no limit
  max_memory: null  # refuse a job whose estimated memory exceeds this [GiB]; null = 80 % of the machine's memory

hydra:
  callbacks:
    # records the run / sweep directory; the end-of-run summary is printed by pipeline/run.py
    summary:
      _target_: pso_payload.pipeline.console.RecordDirectory
    # marks the driver (workers end with it) and starts the reaper of what a killed driver leaves (pipeline/lifetime.py)
    driver_mark:
      _target_: pso_payload.pipeline.hooks.DriverMark
  job:
    name: pso_payload  # the job log is pso_payload.log
    chdir: false
    config:
      override_dirname:
        # runtime switches and the experiment name do not name a job directory
        exclude_keys: [experiment, job.resume, job.record, job.threads, job.progress, job.journal, job.max_flight_steps, job.max_memory]
  # The job writes .hydra/ itself and its log handler tolerates an unwritable directory, so one bad
  # job directory fails that job, not the sweep (src/pso_payload/pipeline/hooks.py).
  output_subdir: null
  job_logging:
    handlers:
      file:
        class: pso_payload.pipeline.hooks.JobFileHandler
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    # one directory per override set (stable when a sweep is extended or rerun: resume)
    subdir: ${hydra.job.override_dirname}
