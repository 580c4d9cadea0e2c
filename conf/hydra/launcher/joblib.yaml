# joblib (loky) on this machine: `hydra/launcher=joblib hydra.launcher.n_jobs=2`. The plugin's launcher with
# one change (src/hydra_plugins/pso_payload_launcher/resilient_joblib.py): a worker killed mid-job (kill -9,
# the out-of-memory killer) costs only its own job: the jobs it took down with it are run again one at a
# time, one that kills its worker again is recorded as failed, and the sweep goes on. Every field is the
# plugin's (hydra_joblib_launcher.config.JobLibLauncherConf, which also validates this file).
_target_: hydra_plugins.pso_payload_launcher.resilient_joblib.ResilientJoblibLauncher
n_jobs: -1
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
