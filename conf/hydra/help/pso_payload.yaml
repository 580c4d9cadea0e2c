# `python -m pso_payload.run --help` (selected in conf/config.yaml: `override hydra/help: pso_payload`).
# Every key named below is checked against the config schema by tests/pipeline/test_cli.py.
app_name: pso_payload.run

header: |
  python -m pso_payload.run [OVERRIDES] [-m]

  Tunes the six virtual-leader gains [k_mx, k_my, k_mz, k_tx, k_ty, k_tz] of an improved artificial
  potential field (IAPF) with PSO (classic, TVIW, SAPSO) or a baseline (DE, CMA-ES, random, LHS,
  NGOpt): a quadrotor carries a payload on an n-link cable through static and moving obstacles, and
  every evaluation is a closed-loop flight scored by J = int t |e| dt (payload error e) plus, by
  default (cost=delivery), a barrier on clearance inside 1 m of the 0.5 m margin, one on the peak
  swing, and a penalty for a payload not delivered at the horizon. One job = one
  optimisation + a recorded re-flight of the best gains, written to its own directory
  (summary.json, Parquet tables, recording.rrd). Every job of a sweep is validated before any runs.
  experiment=paper_literal is the paper's setting taken literally (no margin, J alone, 2 m/s).

footer: |
  Examples:
    python -m pso_payload.run experiment=quick                               # one smoke job (6 x 3 flights)
    python -m pso_payload.run -m variant=classic,tviw,sapso                  # the paper experiment, one job per variant
    python -m pso_payload.run -m variant=classic,de seed=0,1,2 layout=dense hydra/launcher=joblib   # 6 jobs, in parallel

  Afterwards: python -m pso_payload.runs DIR (runs table), python -m pso_payload.report DIR --out reports/NAME
  (figures and statistics), python -m pso_payload.view DIR (recordings in a browser).
  study: not a group of a job; the studies (grids of sweeps and their report, conf/study/) run with
  python -m pso_payload.study NAME [--dry-run].
  Print the composed config without running: --cfg job [OVERRIDES]. Docs: README.md, docs/pipeline.md.
  Hydra's own options: --hydra-help.

template: |
  ${hydra.help.header}
  == Config groups (group=option) ==
  $APP_CONFIG_GROUPS
  hydra/launcher: basic (default, one job after the other), joblib (local processes), ray_local, ray (extra [ray]),
    slurm, submitit_local, submitit_slurm (extra [slurm])

  == Main keys (key=value; units in brackets) ==
  seed                        optimiser seed (integer >= 0); the obstacles are fixed per layout (layout.seed)
  variant.name                classic | tviw | sapso | de | cmaes | random | lhs | ngopt (set by variant=...)
  variant.w, variant.c1, variant.c2   classic PSO inertia weight and acceleration coefficients [-]
  variant.w_min, variant.w_max        TVIW / SAPSO inertia range [-]
  budget.particles, budget.iterations budget of every optimiser: particles x iterations closed-loop flights (paper: 50 x 100)
  variant.v_max_fraction, variant.boundary   PSO velocity clamp [fraction of each gain range], clip | reflect | random
  optim.space                 log (default: the optimisers search log10(gain)) | linear (the gain itself; paper_literal)
  optim.lower, optim.upper    the gains' box in gain units (default [1e-4, 10]; one number or six, k_mx .. k_tz)
  sim.dt                      integration step [s], in (0, 0.02]
  sim.horizon_mode            scenario (default: sim.horizon_factor x straight-line time + sim.horizon_settle [s]) | fixed (sim.horizon [s])
  sim.settle_radius           payload settled within this distance of the target [m]
  sim.collision_margin        a clearance below this counts as a collision [m] (default 0.5)
  sim.swing_limit             a swing beyond this fails the flight [rad] (default 0.7)
  cost.kind                   delivery (default) | safe (J + cost.weight [m s] x int barrier dt, cost.band [m]) | time (J alone)
  scenario.train              K training scenarios per evaluation (scenario=robust: 8 family draws, CVaR)
  sim.disturbance             none | constant | gusts; sim.force_dis [N], sim.torque_dis [N m], sim.gust_std [N]
  layout.seed                 obstacle draw (null = the named layout's); layout.n_static, layout.n_moving [count]
  layout.start, layout.target payload start and target [m] (x, y, z; z down)
  vehicle.m_q                 quadrotor mass [kg]; vehicle.link_masses [kg], vehicle.link_lengths [m] (last = payload)
  planner.v_max, planner.a_max        leader speed [m/s] and acceleration [m/s^2] limits
  planner.rho0                obstacle influence distance [m]
  planner.feedback            vehicle (field at the payload estimated from the vehicle) | leader
  planner=paper|whole_body|cbf|zv|all|cbf_tuned|all_tuned  the paper's leader or the options of issue 20 (docs/model.md §16), off by default:
  planner.whole_body          repulsion from the most critical of quadrotor, cable and payload (true/false)
  planner.cbf, planner.cbf_gamma, planner.cbf_margin   CBF filter on the leader (true/false), rate [1/s], margin [m]
  planner.shaper              none | zv (ZV input shaper at the cable's first pendulum mode)
  planner.tune                planner parameters tuned beside the six gains: [] (default) | cbf_gamma, cbf_margin (need planner.cbf)
  job.resume, job.record, job.progress   skip complete jobs, write recording.rrd, progress bar (true/false)
  job.journal                 replay a killed job's journalled iterations when it runs again (true/false)
  job.threads                 numba threads per job (null = from the environment)
  hydra.sweep.dir, hydra.run.dir      where the jobs go (default multirun/DATE/TIME, outputs/DATE/TIME)

  ${hydra.help.footer}
