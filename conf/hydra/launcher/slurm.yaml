# Slurm through submitit (extra [slurm]): `hydra/launcher=slurm hydra.launcher.partition=...`.
# One job = one task with cpus_per_task cores; numba uses SLURM_CPUS_PER_TASK threads.
defaults:
  - submitit_slurm
  - _self_
timeout_min: 30
cpus_per_task: 2
mem_gb: 4
tasks_per_node: 1
nodes: 1
array_parallelism: 64
