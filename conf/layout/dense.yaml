# Named layout 'dense' (pso_payload.layouts): paper start [0, 0, 0] and target [45, 60, -10].
# Every null field below keeps the named layout's LayoutParams; set one to override it, e.g.
# layout.n_moving=10. seed: null = the layout's own fixed seed (the job's seed only drives the
# optimiser, so variants and seeds are compared on the same obstacles).
name: dense
seed: null
start: null
target: null
n_static: null
n_moving: null
n_blockers: null
box_fraction: null
box_half: null
radius: null
z: null
region: null
speed: null
min_separation: null
clearance: null
moving_horizon: null
max_tries: null
