# Ray (extra [ray]) on an EXISTING cluster: `hydra/launcher=ray_cluster`. Attaches to the cluster at
# $RAY_ADDRESS (e.g. 10.0.0.1:6379, or ray://host:10001 through the Ray client), else `auto` (the
# cluster started on this machine with `ray start`); it never starts a cluster of its own, so no
# cluster means an error, not a silent local run. 1 CPU per job (Ray sets OMP_NUM_THREADS=1 and
# numba follows it). Every node needs this package installed (same version) and ray of the same
# version as the driver. See README "On a Ray cluster".
defaults:
  - ray
  - _self_
ray:
  init:
    address: ${oc.env:RAY_ADDRESS,auto}
    object_store_memory: null  # the plugin's default (75 MB) is refused when joining a cluster: the cluster's own
  remote:
    num_cpus: 1
