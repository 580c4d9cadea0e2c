# Ray (extra [ray]) on a local cluster started on demand; 1 CPU per job (Ray sets
# OMP_NUM_THREADS=1, and numba follows it). Point hydra.launcher.ray.init.address to an
# existing cluster to scale out.
defaults:
  - ray
  - _self_
ray:
  init:
    address: null
    num_cpus: null  # CPUs of the local cluster; null = all
    include_dashboard: false
  remote:
    num_cpus: 1
